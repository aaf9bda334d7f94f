//! Fingerprints of region text: sha256 over the exact bytes.
//!
//! The full form is 64 lowercase hex digits; the page shows the short form
//! `sha256:` + the first 10 hex digits + `…`. No normalisation of any kind happens before
//! hashing: CRLF is hashed as CRLF, a byte-order mark as a byte-order mark.
//!
//! Entry point: [`Fingerprint::of`].

use std::fmt;

use sha2::{Digest, Sha256};

/// The sha256 of some bytes.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Fingerprint([u8; 32]);

/// Number of hex digits the short form shows.
pub const SHORT_HEX_DIGITS: usize = 10;

impl Fingerprint {
    /// Fingerprint `bytes`, exactly as given.
    pub fn of(bytes: impl AsRef<[u8]>) -> Fingerprint {
        Fingerprint(Sha256::digest(bytes.as_ref()).into())
    }

    /// The fingerprint whose digest is `bytes` (a sha256 computed elsewhere).
    pub fn from_digest(bytes: [u8; 32]) -> Fingerprint {
        Fingerprint(bytes)
    }

    /// Parse the full lowercase hex form (64 digits). Anything else gives `None`.
    pub fn from_hex(hex: &str) -> Option<Fingerprint> {
        if hex.len() != 64 {
            return None;
        }
        let mut out = [0u8; 32];
        for (i, pair) in hex.as_bytes().chunks(2).enumerate() {
            let hi = hex_value(pair[0])?;
            let lo = hex_value(pair[1])?;
            out[i] = hi << 4 | lo;
        }
        Some(Fingerprint(out))
    }

    /// The full form: 64 lowercase hex digits.
    pub fn hex(&self) -> String {
        const DIGITS: &[u8; 16] = b"0123456789abcdef";
        let mut s = String::with_capacity(64);
        for b in self.0 {
            s.push(DIGITS[usize::from(b >> 4)] as char);
            s.push(DIGITS[usize::from(b & 0xf)] as char);
        }
        s
    }

    /// The display form: `sha256:` + 10 hex digits + `…`.
    pub fn short(&self) -> String {
        format!("sha256:{}…", &self.hex()[..SHORT_HEX_DIGITS])
    }

    /// The raw 32 bytes.
    pub fn as_bytes(&self) -> &[u8; 32] {
        &self.0
    }
}

fn hex_value(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        _ => None,
    }
}

impl fmt::Display for Fingerprint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.hex())
    }
}

impl fmt::Debug for Fingerprint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Fingerprint({})", self.hex())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::region;
    use std::path::Path;

    #[test]
    fn known_sha256_values() {
        // FIPS 180-2 test vectors.
        assert_eq!(
            Fingerprint::of(b"").hex(),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            Fingerprint::of(b"abc").hex(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(Fingerprint::of(b"abc").short(), "sha256:ba7816bf8f…");
    }

    #[test]
    fn hex_round_trips_and_rejects_other_forms() {
        let f = Fingerprint::of(b"x");
        assert_eq!(Fingerprint::from_hex(&f.hex()), Some(f));
        assert_eq!(Fingerprint::from_hex(&f.hex().to_uppercase()), None);
        assert_eq!(Fingerprint::from_hex(&f.hex()[..63]), None);
        assert_eq!(Fingerprint::from_hex(&"g".repeat(64)), None);
    }

    /// The test vector: `tests/fixtures/vector/vector.py`. Its expected hashes were computed
    /// outside this code, with coreutils on the extracted bytes:
    ///
    /// ```text
    /// sed -n '3,4p' vector.py | sha256sum      # crlf (lines 3-4, CRLF endings)
    /// sed -n '8,9p' vector.py | sha256sum      # unicode
    /// printf '' | sha256sum                    # empty
    /// sed -n '15p' vector.py | sha256sum       # last
    /// ```
    #[test]
    fn python_test_vector() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/vector/vector.py");
        let bytes = std::fs::read(&path).unwrap();
        let regions = region::parse(&path, &bytes).unwrap();
        let got: Vec<(&str, String)> = regions
            .regions
            .iter()
            .map(|r| (r.name.as_str(), Fingerprint::of(&r.text).hex()))
            .collect();
        assert_eq!(
            got,
            vec![
                (
                    "crlf",
                    "680df8de3e5c095d92660cec6dbc7bc25af0ccd1151d6666441cca6f1d19a725".to_string()
                ),
                (
                    "unicode",
                    "7ed4d2a7e47a22c149491ad099c7c54f7893ca85396bc4c5cff30900a7d1e35d".to_string()
                ),
                (
                    "empty",
                    "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855".to_string()
                ),
                (
                    "last",
                    "58fe095a1042792599a4836faf49679faa55f8307528146f070bb0748f54112a".to_string()
                ),
            ]
        );
        assert!(regions.get("crlf").unwrap().text.contains("\r\n"));
    }
}
