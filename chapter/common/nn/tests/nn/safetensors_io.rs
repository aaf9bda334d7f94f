//! safetensors save/load: bit-exact round trips, agreement with the format's
//! reference implementation, and clear errors for bad files.

use std::path::Path;

use nn::{Mlp, NnError};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::bits;

fn sample_mlp() -> Mlp {
    Mlp::new(&[10, 16, 8, 2], 9)
}

/// Writes a file from a raw JSON header and data bytes, padding the header.
fn write_raw(path: &Path, header: &str, data: &[u8]) {
    let mut header = header.to_string();
    while header.len() % 8 != 0 {
        header.push(' ');
    }
    let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    std::fs::write(path, bytes).unwrap();
}

fn load_err(path: &Path) -> NnError {
    match Mlp::load_safetensors(path) {
        Ok(_) => panic!("{} loaded, but should have been rejected", path.display()),
        Err(e) => e,
    }
}

/// Checks the error names the file and says `needle`.
fn assert_err(err: &NnError, path: &Path, needle: &str) {
    let msg = err.to_string();
    assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
    assert!(msg.contains(needle), "message lacks `{needle}`: {msg}");
}

#[test]
fn round_trip_is_bit_exact_with_extras_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.safetensors");
    // Awkward values survive too: -0.0, a NaN with a payload, inf, a subnormal.
    let mut params = sample_mlp().params().to_vec();
    params[0][0] = -0.0;
    params[0][1] = f32::from_bits(0x7fc0_1234);
    params[1][0] = f32::INFINITY;
    params[1][1] = f32::from_bits(1);
    let mlp = Mlp::from_params(&[10, 16, 8, 2], params).unwrap();
    let mean: Vec<f32> = (0..10).map(|i| i as f32 * 0.1).collect();
    let std = vec![0.5f32; 10];
    mlp.save_safetensors(
        &path,
        &[("obs_mean", &mean), ("obs_std", &std), ("empty", &[])],
        &[("seed", "9"), ("format", "chapter policy")],
    )
    .unwrap();

    let loaded = Mlp::load_safetensors_full(&path).unwrap();
    assert_eq!(bits(&loaded.mlp), bits(&mlp));
    assert_eq!(loaded.mlp.sizes(), mlp.sizes());
    let names: Vec<&str> = loaded.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["obs_mean", "obs_std", "empty"], "extras keep the order they were saved in");
    assert_eq!(loaded.extra[0].1, mean);
    assert_eq!(loaded.extra[1].1, std);
    assert!(loaded.extra[2].1.is_empty());
    assert_eq!(
        loaded.metadata,
        [
            ("format".to_string(), "chapter policy".to_string()),
            ("seed".to_string(), "9".to_string())
        ]
    );
    let (plain, extra) = Mlp::load_safetensors(&path).unwrap();
    assert_eq!(bits(&plain), bits(&mlp));
    assert_eq!(extra, loaded.extra);
}

#[test]
fn the_reference_implementation_reads_our_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.safetensors");
    let mlp = sample_mlp();
    let norm = [1.5f32, -2.0, 0.25];
    mlp.save_safetensors(&path, &[("norm", &norm)], &[("k", "v")]).unwrap();
    let bytes = std::fs::read(&path).unwrap();

    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    assert_eq!(header_len % 8, 0, "the header is padded to 8-byte alignment");
    assert_eq!(bytes[8], b'{');

    let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
    let meta = meta.metadata().as_ref().unwrap();
    assert_eq!(meta.get("k").map(String::as_str), Some("v"));
    let st = SafeTensors::deserialize(&bytes).unwrap();
    assert_eq!(st.len(), 2 * mlp.num_layers() + 1);
    for i in 0..mlp.num_layers() {
        let w = st.tensor(&format!("layers.{i}.weight")).unwrap();
        assert_eq!(w.dtype(), Dtype::F32);
        assert_eq!(w.shape(), [mlp.sizes()[i + 1], mlp.sizes()[i]]);
        assert_eq!(w.data(), le_bytes(mlp.weight(i)));
        let b = st.tensor(&format!("layers.{i}.bias")).unwrap();
        assert_eq!(b.shape(), [mlp.sizes()[i + 1]]);
        assert_eq!(b.data(), le_bytes(mlp.bias(i)));
    }
    assert_eq!(st.tensor("norm").unwrap().data(), le_bytes(&norm));
}

#[test]
fn we_read_files_written_by_the_reference_implementation() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("reference.safetensors");
    let mlp = sample_mlp();
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for i in 0..mlp.num_layers() {
        let (fan_in, fan_out) = (mlp.sizes()[i], mlp.sizes()[i + 1]);
        owned.push((format!("layers.{i}.weight"), vec![fan_out, fan_in], le_bytes(mlp.weight(i))));
        owned.push((format!("layers.{i}.bias"), vec![fan_out], le_bytes(mlp.bias(i))));
    }
    owned.push(("obs_mean".into(), vec![2, 5], le_bytes(&[3.0; 10])));
    let views: Vec<(String, TensorView)> = owned
        .iter()
        .map(|(n, s, d)| (n.clone(), TensorView::new(Dtype::F32, s.clone(), d).unwrap()))
        .collect();
    let bytes = safetensors::tensor::serialize(views, None).unwrap();
    std::fs::write(&path, bytes).unwrap();

    let (loaded, extra) = Mlp::load_safetensors(&path).unwrap();
    assert_eq!(bits(&loaded), bits(&mlp));
    assert_eq!(
        extra,
        [("obs_mean".to_string(), vec![3.0; 10])],
        "a 2-D extra comes back flattened"
    );
}

#[test]
fn saving_is_deterministic_and_replaces_the_file_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    std::fs::write(&path, b"old contents").unwrap();
    let mlp = sample_mlp();
    mlp.save_safetensors(&path, &[], &[]).unwrap();
    let first = std::fs::read(&path).unwrap();
    mlp.save_safetensors(&path, &[], &[]).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), first);
    let left: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["p.safetensors"], "no temporary file is left behind");
}

#[test]
fn saving_into_a_missing_directory_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/p.safetensors");
    let err = sample_mlp().save_safetensors(&path, &[], &[]).unwrap_err();
    assert!(matches!(err, NnError::Io { .. }), "{err:?}");
    assert_err(&err, &path, "cannot create a temporary file");
}

#[test]
fn reserved_or_duplicate_names_are_refused_at_save() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    let mlp = sample_mlp();
    for bad in ["layers.0.weight", "layers.extra", "__metadata__", ""] {
        let err = mlp.save_safetensors(&path, &[(bad, &[1.0])], &[]).unwrap_err();
        assert!(matches!(err, NnError::Name { .. }), "{bad}: {err:?}");
        assert_err(&err, &path, "is reserved");
    }
    let err = mlp.save_safetensors(&path, &[("a", &[1.0]), ("a", &[2.0])], &[]).unwrap_err();
    assert_err(&err, &path, "given twice");
    let err = mlp.save_safetensors(&path, &[], &[("k", "1"), ("k", "2")]).unwrap_err();
    assert_err(&err, &path, "given twice");
    assert!(!path.exists(), "nothing is written when saving fails");
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.safetensors");
    let err = load_err(&path);
    assert!(matches!(err, NnError::Io { .. }), "{err:?}");
    assert_err(&err, &path, "cannot read");
}

#[test]
fn short_and_truncated_files_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.safetensors");
    sample_mlp().save_safetensors(&good, &[("norm", &[1.0, 2.0])], &[("a", "b")]).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let path = dir.path().join("bad.safetensors");

    std::fs::write(&path, b"").unwrap();
    assert_err(&load_err(&path), &path, "too short for the 8-byte header length");
    std::fs::write(&path, &bytes[..5]).unwrap();
    assert_err(&load_err(&path), &path, "too short for the 8-byte header length");
    std::fs::write(&path, &bytes[..40]).unwrap();
    assert_err(&load_err(&path), &path, "only 32 bytes follow it");
    std::fs::write(&path, &bytes[..bytes.len() - 4]).unwrap();
    assert_err(&load_err(&path), &path, "truncated or corrupt");
    let mut longer = bytes.clone();
    longer.extend_from_slice(&[0; 4]);
    std::fs::write(&path, &longer).unwrap();
    assert_err(&load_err(&path), &path, "truncated or corrupt");
}

#[test]
fn a_corrupt_header_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    write_raw(&path, "{\"layers.0.weight\": {\"dtype\": \"F32\",", &[]);
    assert_err(&load_err(&path), &path, "not valid JSON");
    write_raw(&path, "[1, 2]", &[]);
    assert_err(&load_err(&path), &path, "not an object");
    let mut bytes = 8u64.to_le_bytes().to_vec();
    bytes.extend_from_slice(&[0xff; 8]);
    std::fs::write(&path, bytes).unwrap();
    assert_err(&load_err(&path), &path, "not UTF-8");
    let mut bytes = u64::MAX.to_le_bytes().to_vec();
    bytes.extend_from_slice(b"{}");
    std::fs::write(&path, bytes).unwrap();
    assert_err(&load_err(&path), &path, "more than the format allows");
}

/// A one-layer (2 → 1) file with the given entries for weight and bias.
fn one_layer(path: &Path, weight: &str, bias: &str, data_len: usize) {
    let header = format!("{{\"layers.0.weight\": {weight}, \"layers.0.bias\": {bias}}}");
    write_raw(path, &header, &vec![0u8; data_len]);
}

#[test]
fn wrong_dtypes_offsets_and_names_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    let bias = r#"{"dtype": "F32", "shape": [1], "data_offsets": [8, 12]}"#;

    one_layer(&path, r#"{"dtype": "F32", "shape": [1, 2], "data_offsets": [0, 8]}"#, bias, 12);
    Mlp::load_safetensors(&path).expect("the well-formed case loads");

    one_layer(
        &path,
        r#"{"dtype": "F16", "shape": [1, 2], "data_offsets": [0, 4]}"#,
        r#"{"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}"#,
        8,
    );
    assert_err(&load_err(&path), &path, "dtype is F16, but only F32");
    one_layer(&path, r#"{"dtype": "F32", "shape": [1, 2], "data_offsets": [0, 4]}"#, bias, 12);
    assert_err(&load_err(&path), &path, "span 4 bytes, but shape [1, 2] of F32 needs 8");
    one_layer(&path, r#"{"dtype": "F32", "shape": [1, 2], "data_offsets": [4, 12]}"#, bias, 12);
    assert_err(&load_err(&path), &path, "back to back");
    one_layer(&path, r#"{"dtype": "F32", "shape": [1, 2]}"#, bias, 12);
    assert_err(&load_err(&path), &path, "`data_offsets` is missing");
    one_layer(&path, r#"{"dtype": "F32", "shape": [1, -2], "data_offsets": [0, 8]}"#, bias, 12);
    assert_err(&load_err(&path), &path, "`shape` is missing or not a list");

    write_raw(
        &path,
        r#"{"layers.0.weight": {"dtype": "F32", "shape": [1, 2], "data_offsets": [0, 8]}}"#,
        &[0; 8],
    );
    assert_err(&load_err(&path), &path, "`layers.0.bias` is missing");
    write_raw(
        &path,
        r#"{"layers.0.kernel": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}}"#,
        &[0; 4],
    );
    assert_err(&load_err(&path), &path, "unexpected tensor `layers.0.kernel`");
    write_raw(
        &path,
        r#"{"norm": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}}"#,
        &[0; 4],
    );
    assert_err(&load_err(&path), &path, "no `layers.0.weight`");
    write_raw(&path, r#"{"__metadata__": {"k": 1}}"#, &[]);
    assert_err(&load_err(&path), &path, "metadata entry `k` is not a string");
}

#[test]
fn mismatched_layer_shapes_are_shape_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    let bias = r#"{"dtype": "F32", "shape": [1], "data_offsets": [8, 12]}"#;

    one_layer(&path, r#"{"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}"#, bias, 12);
    let err = load_err(&path);
    assert!(matches!(err, NnError::Shape { .. }), "{err:?}");
    assert_err(&err, &path, "must be 2-D");
    one_layer(
        &path,
        r#"{"dtype": "F32", "shape": [1, 2], "data_offsets": [0, 8]}"#,
        r#"{"dtype": "F32", "shape": [1, 1], "data_offsets": [8, 12]}"#,
        12,
    );
    assert_err(&load_err(&path), &path, "it must be [1]");

    // Two layers whose widths do not chain: 2 → 3, then 4 → 1.
    let header = r#"{
        "layers.0.weight": {"dtype": "F32", "shape": [3, 2], "data_offsets": [0, 24]},
        "layers.0.bias":   {"dtype": "F32", "shape": [3],    "data_offsets": [24, 36]},
        "layers.1.weight": {"dtype": "F32", "shape": [1, 4], "data_offsets": [36, 52]},
        "layers.1.bias":   {"dtype": "F32", "shape": [1],    "data_offsets": [52, 56]}}"#;
    write_raw(&path, header, &[0; 56]);
    let err = load_err(&path);
    assert!(matches!(err, NnError::Shape { .. }), "{err:?}");
    assert_err(&err, &path, "its input width must be 3, the output width of layers.0");
}

fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}
