//! Saving and loading an [`Mlp`] in the safetensors format.
//!
//! Layout: an 8-byte little-endian header length `N`, `N` bytes of JSON
//! (padded with spaces so the data starts 8-byte aligned), then the tensors'
//! raw little-endian bytes back to back. The JSON maps each tensor name to
//! `{"dtype": "F32", "shape": [...], "data_offsets": [begin, end]}` (offsets
//! relative to the start of the data) and may hold a `"__metadata__"` map of
//! strings to strings. Layer `i` is stored as `layers.{i}.weight`
//! (`[out, in]`) and `layers.{i}.bias` (`[out]`), the names of a
//! PyTorch `nn.ModuleList` called `layers` holding `nn.Linear`s; callers may
//! add their own f32 tensors.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use crate::{Mlp, NnError};

/// The safetensors reference implementation refuses headers larger than this.
const MAX_HEADER_LEN: u64 = 100_000_000;
const METADATA_KEY: &str = "__metadata__";
const LAYER_PREFIX: &str = "layers.";

/// An [`Mlp`] read back from a file, with everything else the file held.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// The network.
    pub mlp: Mlp,
    /// The extra tensors, flattened, in the order they were saved.
    pub extra: Vec<(String, Vec<f32>)>,
    /// The `__metadata__` string map, sorted by key.
    pub metadata: Vec<(String, String)>,
}

impl Mlp {
    /// Writes the network to `path` in the safetensors format, with `extra`
    /// 1-D f32 tensors (e.g. an observation normaliser) and `metadata` strings.
    ///
    /// The file is written to a temporary file in the same directory and
    /// renamed into place, so a reader never sees half a file. The same
    /// network and arguments always give the same bytes.
    ///
    /// Extra names must be non-empty, unique, and must not start with
    /// `layers.` (the network's own names) or be `__metadata__`.
    pub fn save_safetensors(
        &self,
        path: &Path,
        extra: &[(&str, &[f32])],
        metadata: &[(&str, &str)],
    ) -> Result<(), NnError> {
        let bytes = encode(self, path, extra, metadata)?;
        write_atomically(path, &bytes)
    }

    /// Reads a network saved by [`Mlp::save_safetensors`] (or any safetensors
    /// file of F32 tensors named `layers.{i}.weight` / `layers.{i}.bias`).
    /// Returns the network and the other tensors by name, flattened, in the
    /// order they are stored.
    // The tuple is the signature the chapter codes against; `Loaded` names it.
    #[allow(clippy::type_complexity)]
    pub fn load_safetensors(path: &Path) -> Result<(Mlp, Vec<(String, Vec<f32>)>), NnError> {
        let loaded = Mlp::load_safetensors_full(path)?;
        Ok((loaded.mlp, loaded.extra))
    }

    /// Reads a network from the bytes of a safetensors file (as
    /// [`Mlp::load_safetensors_full`] does from a file), for callers without a
    /// file system such as a WebAssembly page; `source` names the bytes in errors.
    pub fn decode_safetensors(bytes: &[u8], source: &Path) -> Result<Loaded, NnError> {
        decode(bytes, source)
    }

    /// Like [`Mlp::load_safetensors`], also returning the `__metadata__` map.
    pub fn load_safetensors_full(path: &Path) -> Result<Loaded, NnError> {
        let bytes = fs::read(path).map_err(|source| NnError::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        })?;
        decode(&bytes, path)
    }
}

fn encode(
    mlp: &Mlp,
    path: &Path,
    extra: &[(&str, &[f32])],
    metadata: &[(&str, &str)],
) -> Result<Vec<u8>, NnError> {
    let name_err = |reason: String| NnError::Name { path: path.to_path_buf(), reason };
    // (name, shape, values) in storage order: the layers, then the extras.
    let mut tensors: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
    for i in 0..mlp.num_layers() {
        let (fan_in, fan_out) = (mlp.sizes()[i], mlp.sizes()[i + 1]);
        tensors.push((format!("layers.{i}.weight"), vec![fan_out, fan_in], mlp.weight(i)));
        tensors.push((format!("layers.{i}.bias"), vec![fan_out], mlp.bias(i)));
    }
    for (k, &(name, values)) in extra.iter().enumerate() {
        if name.is_empty() || name == METADATA_KEY || name.starts_with(LAYER_PREFIX) {
            return Err(name_err(format!(
                "extra tensor name `{name}` is reserved (empty, `{METADATA_KEY}` or starting with `{LAYER_PREFIX}`); choose another name"
            )));
        }
        if extra[..k].iter().any(|&(other, _)| other == name) {
            return Err(name_err(format!(
                "extra tensor name `{name}` is given twice; names must be unique"
            )));
        }
        tensors.push((name.to_string(), vec![values.len()], values));
    }

    let mut header = Map::new();
    if !metadata.is_empty() {
        let mut meta = Map::new();
        for &(key, value) in metadata {
            if meta.insert(key.to_string(), json!(value)).is_some() {
                return Err(name_err(format!(
                    "metadata key `{key}` is given twice; keys must be unique"
                )));
            }
        }
        header.insert(METADATA_KEY.to_string(), Value::Object(meta));
    }
    let mut offset = 0usize;
    for (name, shape, values) in &tensors {
        let end = offset + 4 * values.len();
        header.insert(
            name.clone(),
            json!({ "dtype": "F32", "shape": shape, "data_offsets": [offset, end] }),
        );
        offset = end;
    }
    let mut header = serde_json::to_string(&Value::Object(header))
        .expect("a map of strings and numbers always serialises");
    while header.len() % 8 != 0 {
        header.push(' ');
    }

    let mut bytes = Vec::with_capacity(8 + header.len() + offset);
    bytes.extend_from_slice(&(header.len() as u64).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for (_, _, values) in &tensors {
        for v in values.iter() {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(bytes)
}

/// Writes `bytes` to a fresh temporary file beside `path`, then renames it
/// over `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), NnError> {
    let io_err = |action: &'static str, at: &Path| {
        let at = at.to_path_buf();
        move |source| NnError::Io { action, path: at, source }
    };
    let file_name = path.file_name().ok_or_else(|| NnError::Name {
        path: path.to_path_buf(),
        reason: "the path has no file name; pass a path like `dir/policy.safetensors`".into(),
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    // create_new makes the temporary name ours alone, even if several
    // writers save to the same directory at once.
    let mut attempt = 0u32;
    let (tmp, mut file) = loop {
        let mut name = std::ffi::OsString::from(".");
        name.push(file_name);
        name.push(format!(".tmp{}-{attempt}", std::process::id()));
        let tmp = dir.join(name);
        match fs::OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => break (tmp, file),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 1000 => {
                attempt += 1;
            }
            Err(e) => return Err(io_err("create a temporary file for", path)(e)),
        }
    };
    let written =
        file.write_all(bytes).and_then(|()| file.sync_all()).map_err(io_err("write", &tmp));
    drop(file);
    let renamed =
        written.and_then(|()| fs::rename(&tmp, path).map_err(io_err("rename into", path)));
    if renamed.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    renamed
}

/// One tensor's entry in the header.
struct Entry {
    name: String,
    shape: Vec<usize>,
    begin: usize,
    end: usize,
}

fn decode(bytes: &[u8], path: &Path) -> Result<Loaded, NnError> {
    let format = |reason: String| NnError::Format { path: path.to_path_buf(), reason };
    let Some(len_bytes) = bytes.get(..8) else {
        return Err(format(format!(
            "the file is {} bytes, too short for the 8-byte header length (truncated, or not a safetensors file)",
            bytes.len()
        )));
    };
    let header_len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes"));
    if header_len > MAX_HEADER_LEN {
        return Err(format(format!(
            "the header length field says {header_len} bytes, more than the format allows ({MAX_HEADER_LEN}): not a safetensors file"
        )));
    }
    let header_end = 8 + header_len as usize;
    let Some(header) = bytes.get(8..header_end) else {
        return Err(format(format!(
            "the header length field says {header_len} bytes, but only {} bytes follow it (truncated file?)",
            bytes.len() - 8
        )));
    };
    let header = std::str::from_utf8(header)
        .map_err(|e| format(format!("the header is not UTF-8 ({e})")))?;
    let header: Value = serde_json::from_str(header)
        .map_err(|e| format(format!("the header is not valid JSON ({e})")))?;
    let Value::Object(header) = header else {
        return Err(format("the header is JSON but not an object".into()));
    };

    let mut metadata = Vec::new();
    let mut entries = Vec::new();
    for (name, info) in &header {
        if name == METADATA_KEY {
            let Value::Object(map) = info else {
                return Err(format(format!("`{METADATA_KEY}` is not a JSON object")));
            };
            for (key, value) in map {
                let Value::String(value) = value else {
                    return Err(format(format!(
                        "metadata entry `{key}` is not a string (safetensors metadata maps strings to strings)"
                    )));
                };
                metadata.push((key.clone(), value.clone()));
            }
            continue;
        }
        entries.push(
            parse_entry(name, info)
                .map_err(|reason| format(format!("tensor `{name}`: {reason}")))?,
        );
    }

    // The tensors must tile the data section exactly, as the format requires.
    entries.sort_by_key(|e| (e.begin, e.end));
    let data = &bytes[header_end..];
    let mut cursor = 0usize;
    for e in &entries {
        if e.begin != cursor {
            return Err(format(format!(
                "tensor `{}` starts at data offset {}, expected {cursor} (tensors must be stored back to back)",
                e.name, e.begin
            )));
        }
        cursor = e.end;
    }
    if cursor != data.len() {
        return Err(format(format!(
            "the header describes {cursor} bytes of tensor data, but the file holds {} bytes after the header (truncated or corrupt file?)",
            data.len()
        )));
    }

    // Per layer index: [weight, bias], each (shape, values) once seen.
    type Tensor = (Vec<usize>, Vec<f32>);
    let mut layers: Vec<[Option<Tensor>; 2]> = Vec::new();
    let mut extra = Vec::new();
    for e in entries {
        let values: Vec<f32> = data[e.begin..e.end]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        let Some(rest) = e.name.strip_prefix(LAYER_PREFIX) else {
            extra.push((e.name, values));
            continue;
        };
        let (index, kind) = rest
            .split_once('.')
            .and_then(|(digits, kind)| {
                let slot = match kind {
                    "weight" => 0,
                    "bias" => 1,
                    _ => return None,
                };
                // Only canonical indices: "01" or "+1" would alias "1".
                let i: usize = digits.parse().ok().filter(|i: &usize| i.to_string() == digits)?;
                Some((i, slot))
            })
            .ok_or_else(|| {
                format(format!(
                    "unexpected tensor `{}`: names under `{LAYER_PREFIX}` must be `layers.{{i}}.weight` or `layers.{{i}}.bias`",
                    e.name
                ))
            })?;
        if index >= 1024 {
            return Err(format(format!(
                "tensor `{}` names layer {index}; more than 1024 layers is not an MLP this crate builds",
                e.name
            )));
        }
        if layers.len() <= index {
            layers.resize_with(index + 1, || [None, None]);
        }
        layers[index][kind] = Some((e.shape, values));
    }
    if layers.is_empty() {
        return Err(format(
            "it has no `layers.0.weight` tensor, so it does not hold an MLP".into(),
        ));
    }

    let mut sizes = Vec::new();
    let mut params = Vec::new();
    for (i, layer) in layers.into_iter().enumerate() {
        let [weight, bias] = layer;
        let missing = |kind: &str| format(format!("tensor `layers.{i}.{kind}` is missing"));
        let (w_shape, w) = weight.ok_or_else(|| missing("weight"))?;
        let (b_shape, b) = bias.ok_or_else(|| missing("bias"))?;
        let shape_err = |kind: &str, found: &[usize], expected: String| NnError::Shape {
            path: path.to_path_buf(),
            tensor: format!("layers.{i}.{kind}"),
            found: found.to_vec(),
            expected,
        };
        let &[fan_out, fan_in] = w_shape.as_slice() else {
            return Err(shape_err("weight", &w_shape, "a weight must be 2-D, [out, in]".into()));
        };
        if fan_out == 0 || fan_in == 0 {
            return Err(shape_err("weight", &w_shape, "layer widths must be non-zero".into()));
        }
        if i == 0 {
            sizes.push(fan_in);
        } else if sizes[i] != fan_in {
            return Err(shape_err(
                "weight",
                &w_shape,
                format!(
                    "its input width must be {}, the output width of layers.{}",
                    sizes[i],
                    i - 1
                ),
            ));
        }
        if b_shape != [fan_out] {
            return Err(shape_err(
                "bias",
                &b_shape,
                format!("it must be [{fan_out}], matching layers.{i}.weight's {w_shape:?}"),
            ));
        }
        sizes.push(fan_out);
        params.push(w);
        params.push(b);
    }
    let mlp = Mlp::from_params(&sizes, params).map_err(|e| format(e.to_string()))?;
    Ok(Loaded { mlp, extra, metadata })
}

fn parse_entry(name: &str, info: &Value) -> Result<Entry, String> {
    let Value::Object(info) = info else {
        return Err("its header entry is not a JSON object".into());
    };
    match info.get("dtype") {
        Some(Value::String(d)) if d == "F32" => {}
        Some(Value::String(d)) => {
            return Err(format!("dtype is {d}, but only F32 tensors can be loaded"))
        }
        _ => return Err("`dtype` is missing or not a string".into()),
    }
    let shape = info
        .get("shape")
        .and_then(Value::as_array)
        .and_then(|dims| {
            dims.iter()
                .map(|d| d.as_u64().and_then(|d| usize::try_from(d).ok()))
                .collect::<Option<Vec<usize>>>()
        })
        .ok_or("`shape` is missing or not a list of non-negative integers")?;
    let offsets = info
        .get("data_offsets")
        .and_then(Value::as_array)
        .and_then(|o| match o.as_slice() {
            [b, e] => Some((b.as_u64()?, e.as_u64()?)),
            _ => None,
        })
        .ok_or("`data_offsets` is missing or not a pair of non-negative integers")?;
    let (begin, end) = (
        usize::try_from(offsets.0).map_err(|_| "data offset too large")?,
        usize::try_from(offsets.1).map_err(|_| "data offset too large")?,
    );
    let bytes =
        shape.iter().try_fold(4usize, |acc, &d| acc.checked_mul(d)).ok_or("its shape overflows")?;
    if end < begin {
        return Err(format!("data_offsets [{begin}, {end}] end before they begin"));
    }
    if end - begin != bytes {
        return Err(format!(
            "data_offsets [{begin}, {end}] span {} bytes, but shape {shape:?} of F32 needs {bytes}",
            end - begin
        ));
    }
    Ok(Entry { name: name.to_string(), shape, begin, end })
}

#[cfg(test)]
mod tests {
    use super::*;

    // Exhaustive damage to a valid file, decoded from memory (the file-based
    // error messages are tested in tests/nn/safetensors_io.rs).
    fn valid_file() -> Vec<u8> {
        let mlp = Mlp::new(&[3, 4, 2], 0);
        encode(&mlp, Path::new("p"), &[("norm", &[1.0, 2.0])], &[("k", "v")]).unwrap()
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = valid_file();
        assert!(decode(&bytes, Path::new("p")).is_ok());
        for len in 0..bytes.len() {
            assert!(
                decode(&bytes[..len], Path::new("p")).is_err(),
                "cut to {len} bytes but loaded"
            );
        }
    }

    #[test]
    fn byte_flips_never_panic() {
        let bytes = valid_file();
        let mut loaded = 0;
        for i in 0..bytes.len() {
            for flip in [0x01u8, 0x20, 0x80, 0xff] {
                let mut bad = bytes.clone();
                bad[i] ^= flip;
                // A flipped data byte still makes a valid file; a flipped
                // header byte may or may not. Either way: an answer, no panic.
                loaded += usize::from(decode(&bad, Path::new("p")).is_ok());
            }
        }
        assert!(loaded > 0, "flipping data bytes should still load");
    }

    #[test]
    fn header_is_padded_to_eight_bytes() {
        for extra_len in 0..8 {
            let name = "x".repeat(extra_len + 1);
            let mlp = Mlp::new(&[1, 1], 0);
            let bytes = encode(&mlp, Path::new("p"), &[(&name, &[0.0])], &[]).unwrap();
            let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
            assert_eq!(n % 8, 0);
            assert_eq!(bytes.len(), 8 + n + 4 * 3);
        }
    }
}
