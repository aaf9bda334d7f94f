//! The measured numbers a page can show: each with the binding that shows it, and how a
//! number is written with a fixed number of decimals.

/// A measured number the prose could show, and the binding that shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The number.
    pub value: QuantityValue,
    /// The tera expression of the value, e.g. `seed0.points[0].rate` or `seed0.points[0].ci` (for
    /// a bound of an interval, the interval).
    pub path: String,
    /// Whether `path` is an interval (`[lo, hi]`) of which the value is one bound.
    pub interval: bool,
}

/// The kinds of measured number.
#[derive(Debug, Clone, PartialEq)]
pub enum QuantityValue {
    /// A rate, an interval bound or a difference of rates: shown as a decimal or a
    /// percentage.
    Fraction(f64),
    /// Any other measured decimal (e.g. a z value).
    Number(f64),
    /// Successes out of trials: `k/n`, from an object's fields `k` and `n` (`fields` is
    /// None: the binding is `| kn`) or two other fields such as `val_k` and `val_n`.
    Count {
        /// Successes.
        k: u64,
        /// Trials.
        n: u64,
        /// The two fields' names, when they are not `k` and `n`.
        fields: Option<(String, String)>,
    },
}

/// `v` with `digits` decimals, never `-0.0`.
pub fn fixed(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}
