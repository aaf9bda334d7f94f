//! Data bindings: the prose's tera context, built from the chapter's measured records and
//! its rows of the wall-clock ledger, with the number filters, the generic filters over
//! lists and the checked-claim function; and the prose's expressions evaluated one at a
//! time, so every problem has its own line.
//!
//! The context (names are part of the prose's contract):
//!
//! - `seeds`: every record's *view*, sorted by seed; `seed0`, `seed1`, …: each seed's
//!   view; `default`: the view of `meta.default_seed` (0 when unset); `n_records`.
//! - A view is the record's `metrics` (whatever object the artifact wrote) plus `seed`
//!   and `provenance`. The tool derives nothing from metrics: a chapter computes what it
//!   needs with the filters below, or has its artifact write it.
//! - `wallclock`: this chapter's ledger rows `{tier, wallclock_min, config_hash, commit,
//!   date, status}` (`wallclock_min` is a number, empty for PENDING rows); `meta`.
//!
//! Number filters: `pct`, `num`, `signed`, `ci`, `ci_pct`, `signed_ci`, `sci` (each with
//! `digits`, and `scale` to multiply first, e.g. `scale=100` for percentage points),
//! `kn`, `minutes`. List filters: `min`, `max`, `sum`, `argmax`, `argmin` (ties go to the
//! earlier element), `all`, `any` (of booleans), `drops` (for each element, whether it is
//! below the largest element before it), each with an optional `attribute` to read from
//! every element first; `pad(width, right=false)`. The function `claim(text=...,
//! holds=...)` renders `text` when `holds` is true and fails naming the claim when it is
//! false.
//!
//! Entry points: [`view`] (one record), [`Data::new`] (the context), [`expand`].

use std::collections::{BTreeMap, HashMap};

use serde_json::{json, Map, Value};

use crate::measurement::ledger::{Row, Status};
use crate::measurement::measured::Record;
use crate::prose::document::{self as prose, Expression, ExpressionKind, Prose};
use crate::prose::quantity::{fixed, Quantity, QuantityValue};
use crate::tree::chapter::Meta;

/// What a filter or function of the prose reports through tera's error when the data,
/// not the template, is the problem. It travels as the error's source, so [`classify`]
/// finds it by type, however tera wraps it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Signal {
    /// A checked claim is false.
    #[error("the claim is false: {0}")]
    FalseClaim(String),
    /// A value a filter needed, which the data does not have: why.
    #[error("{0}")]
    Missing(String),
    /// A wall-clock figure of a PENDING ledger row.
    #[error("the ledger row is PENDING")]
    Pending,
}

impl Signal {
    /// Tera's error carrying the signal.
    fn raise(self) -> tera::Error {
        tera::Error::chain(self.to_string(), self)
    }

    /// The signal in `error`'s chain of causes, if there is one.
    fn of(error: &tera::Error) -> Option<&Signal> {
        let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(error);
        while let Some(e) = cause {
            if let Some(signal) = e.downcast_ref::<Signal>() {
                return Some(signal);
            }
            cause = e.source();
        }
        None
    }
}

/// A value a filter needed but the data does not have.
fn missing(why: String) -> tera::Error {
    Signal::Missing(why).raise()
}

/// The context's names that hold measured data (an undefined one is a missing
/// measurement, not a template error).
const DATA_NAMES: [&str; 6] = ["seeds", "default", "n_records", "wallclock", "seed", "experiments"];

/// The prose's data: its tera context, and every measured number in it.
#[derive(Debug, Clone)]
pub struct Data {
    /// The context the prose is rendered with.
    pub context: tera::Context,
    /// Every measured number, for the hand-typed-number check.
    pub quantities: Vec<Quantity>,
    /// The seeds that have records.
    pub seeds: Vec<u64>,
}

/// A problem with one of the prose's expressions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Problem {
    /// It binds to a seed or field that no record has.
    Missing {
        /// The expression, as written.
        expression: String,
        /// Why it has no value.
        reason: String,
    },
    /// A checked claim is false for the current records.
    FalseClaim {
        /// The claim's text.
        text: String,
    },
    /// It shows the wall-clock of a ledger row that is PENDING.
    Pending {
        /// The expression, as written.
        expression: String,
    },
    /// A claim that cannot fail, or a `set` that rebinds a name the tool provides.
    Misuse {
        /// What is wrong, ending with what to write instead.
        message: String,
    },
    /// Any other template error.
    Template {
        /// Tera's explanation.
        message: String,
    },
}

fn number(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn get<'a>(v: &'a Value, key: &str) -> Option<&'a Value> {
    v.as_object().and_then(|m| m.get(key))
}

/// The view of one record: its metrics (an object, see [`measured::parse`]) plus `seed`
/// and `provenance`. Nothing is derived: what a chapter needs beyond its metrics, it
/// computes with the generic filters or writes into its own `metrics.json`.
///
/// [`measured::parse`]: crate::measurement::measured::parse
pub fn view(record: &Record) -> Value {
    let mut out = match &record.metrics {
        Value::Object(metrics) => metrics.clone(),
        _ => Map::new(),
    };
    out.insert("seed".into(), json!(record.seed));
    out.insert(
        "provenance".into(),
        serde_json::to_value(&record.provenance).unwrap_or(Value::Null),
    );
    Value::Object(out)
}

/// Every measured number of `value` (a view's metrics), named by its binding under `path`.
///
/// - a non-integer number: a [`QuantityValue::Fraction`] when it lies in [-1, 1] (a rate,
///   an interval bound, a difference of rates), else a [`QuantityValue::Number`];
/// - an array of exactly two numbers: an interval, each bound a quantity of the interval;
/// - an object with whole-number fields `k` and `n` (or `<p>k` and `<p>n`, e.g. `val_k`
///   and `val_n`): a count `k/n`.
///
/// Whole numbers on their own are not measurements (counts, indices, sizes). `provenance`
/// is not walked.
fn quantities_of(view: &Value, path: &str, out: &mut Vec<Quantity>) {
    quantities_in(view, path, true, out)
}

/// The quantities of `value` at `path`; `top` when it is a whole view, whose
/// `provenance` is not a measurement.
fn quantities_in(value: &Value, path: &str, top: bool, out: &mut Vec<Quantity>) {
    let fraction = |v: f64| {
        if (-1.0..=1.0).contains(&v) {
            QuantityValue::Fraction(v)
        } else {
            QuantityValue::Number(v)
        }
    };
    match value {
        Value::Number(n) if n.is_f64() => {
            if let Some(v) = n.as_f64().filter(|v| v.fract() != 0.0) {
                out.push(Quantity { value: fraction(v), path: path.to_string(), interval: false });
            }
        }
        Value::Array(items) => {
            let bounds: Vec<f64> = items.iter().filter_map(Value::as_f64).collect();
            if items.len() == 2 && bounds.len() == 2 {
                for v in bounds.into_iter().filter(|v| v.fract() != 0.0) {
                    out.push(Quantity {
                        value: fraction(v),
                        path: path.to_string(),
                        interval: true,
                    });
                }
                return;
            }
            for (i, item) in items.iter().enumerate() {
                quantities_in(item, &format!("{path}[{i}]"), false, out);
            }
        }
        Value::Object(fields) => {
            for (key, k) in fields {
                let Some(prefix) = key.strip_suffix('k') else { continue };
                let n = fields.get(&format!("{prefix}n")).and_then(Value::as_u64);
                if let (Some(k), Some(n)) = (k.as_u64(), n) {
                    let count = if prefix.is_empty() {
                        None
                    } else {
                        Some((format!("{prefix}k"), format!("{prefix}n")))
                    };
                    out.push(Quantity {
                        value: QuantityValue::Count { k, n, fields: count },
                        path: path.to_string(),
                        interval: false,
                    });
                }
            }
            for (key, item) in fields {
                if top && key == "provenance" {
                    continue;
                }
                let child = if is_identifier(key) {
                    format!("{path}.{key}")
                } else {
                    format!("{path}[{}]", Value::String(key.clone()))
                };
                quantities_in(item, &child, false, out);
            }
        }
        _ => {}
    }
}

fn is_identifier(key: &str) -> bool {
    key.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Data {
    /// The context for `meta`'s prose from `views` (seed → view, see [`view`]), the
    /// views of each experiment's records (name → seed → view) and the chapter's ledger
    /// `rows`.
    pub fn new(
        meta: &Meta,
        views: &BTreeMap<u64, Value>,
        experiments: &BTreeMap<String, BTreeMap<u64, Value>>,
        rows: &[&Row],
    ) -> Data {
        let mut context = tera::Context::new();
        context.insert("meta", meta);
        let seeds: Vec<u64> = views.keys().copied().collect();
        context.insert("seeds", &views.values().collect::<Vec<_>>());
        for (seed, view) in views {
            context.insert(format!("seed{seed}"), view);
        }
        if let Some(view) = views.get(&meta.default_seed.unwrap_or(0)) {
            context.insert("default", view);
        }
        context.insert("n_records", &views.len());
        let wallclock: Vec<Value> = rows
            .iter()
            .map(|r| {
                let minutes = match r.status {
                    Status::Measured => {
                        r.wallclock_min.parse::<f64>().map_or(json!(""), |m| json!(m))
                    }
                    Status::Pending => json!(""),
                };
                json!({
                    "tier": r.tier,
                    "wallclock_min": minutes,
                    "config_hash": r.config_hash,
                    "commit": r.commit,
                    "date": r.date,
                    "status": r.status,
                })
            })
            .collect();
        context.insert("wallclock", &wallclock);
        // `experiments.NAME.seeds` and `experiments.NAME.seed0`, for every experiment
        // meta.yaml declares (measured or not).
        let mut by_name = serde_json::Map::new();
        for name in meta.experiments.keys() {
            let mut entry = serde_json::Map::new();
            let views = experiments.get(name);
            let seeds: Vec<&Value> = views.map(|v| v.values().collect()).unwrap_or_default();
            entry.insert("seeds".into(), json!(seeds));
            for (seed, view) in views.into_iter().flatten() {
                entry.insert(format!("seed{seed}"), view.clone());
            }
            by_name.insert(name.clone(), Value::Object(entry));
        }
        context.insert("experiments", &by_name);

        let mut quantities = Vec::new();
        for (seed, view) in views {
            quantities_of(view, &format!("seed{seed}"), &mut quantities);
        }
        for (name, views) in experiments {
            for (seed, view) in views {
                quantities_of(view, &format!("experiments.{name}.seed{seed}"), &mut quantities);
            }
        }
        Data { context, quantities, seeds }
    }
}

/// `v` with `digits` decimals and a sign: `+0.064`, `-0.010`, `+0.000`.
pub fn signed(v: f64, digits: usize) -> String {
    let s = fixed(v, digits);
    if s.starts_with('-') {
        s
    } else {
        format!("+{s}")
    }
}

/// `v` as a percentage with `digits` decimals: 0.05 → `5.0%`.
pub fn pct(v: f64, digits: usize) -> String {
    format!("{}%", fixed(v * 100.0, digits))
}

type Args = HashMap<String, Value>;

fn digits(args: &Args, default: usize) -> tera::Result<usize> {
    match args.get("digits") {
        None => Ok(default),
        Some(v) => match v.as_u64() {
            Some(d) if d <= 12 => Ok(d as usize),
            _ => Err(tera::Error::msg(format!(
                "`digits` must be a whole number from 0 to 12, not {v}"
            ))),
        },
    }
}

fn want_number(filter: &str, v: &Value) -> tera::Result<f64> {
    number(v).ok_or_else(|| missing(format!("`{filter}` needs a number, and the value is {v}")))
}

fn want_pair(filter: &str, v: &Value) -> tera::Result<[f64; 2]> {
    match v.as_array().map(Vec::as_slice) {
        Some([a, b]) => Ok([want_number(filter, a)?, want_number(filter, b)?]),
        _ => Err(missing(format!("`{filter}` needs an interval [lo, hi], and the value is {v}"))),
    }
}

fn scale(args: &Args) -> tera::Result<f64> {
    match args.get("scale") {
        None => Ok(1.0),
        Some(v) => v
            .as_f64()
            .filter(|s| s.is_finite())
            .ok_or_else(|| tera::Error::msg(format!("`scale` must be a number, not {v}"))),
    }
}

/// The list a list filter works on: `v` itself, or each element's `attribute` (a dotted
/// path) when one is given.
fn list_of(filter: &str, v: &Value, args: &Args) -> tera::Result<Vec<Value>> {
    let items = v
        .as_array()
        .ok_or_else(|| missing(format!("`{filter}` needs a list, and the value is {v}")))?;
    let Some(attribute) = args.get("attribute") else { return Ok(items.clone()) };
    let attribute = attribute.as_str().ok_or_else(|| {
        tera::Error::msg(format!("`{filter}`: `attribute` must be a string, not {attribute}"))
    })?;
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            attribute
                .split('.')
                .try_fold(item, |v, key| v.get(key))
                .cloned()
                .ok_or_else(|| missing(format!("`{filter}`: element {i} has no `{attribute}`")))
        })
        .collect()
}

fn numbers_of(filter: &str, v: &Value, args: &Args) -> tera::Result<Vec<f64>> {
    let items = list_of(filter, v, args)?;
    if items.is_empty() {
        return Err(missing(format!("`{filter}` needs a non-empty list")));
    }
    items.iter().map(|item| want_number(filter, item)).collect()
}

fn bools_of(filter: &str, v: &Value, args: &Args) -> tera::Result<Vec<bool>> {
    list_of(filter, v, args)?
        .iter()
        .map(|item| {
            item.as_bool().ok_or_else(|| {
                missing(format!("`{filter}` needs true-or-false values, and one is {item}"))
            })
        })
        .collect()
}

/// The index of the first element that `better` prefers to every earlier one.
fn arg_best(values: &[f64], better: fn(f64, f64) -> bool) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if better(v, values[best]) {
            best = i;
        }
    }
    best
}

/// Whether each value is below the largest value before it (false for the first).
pub fn drops(values: &[f64]) -> Vec<bool> {
    let mut max_before = f64::NEG_INFINITY;
    values
        .iter()
        .map(|&v| {
            let drop = v < max_before;
            max_before = max_before.max(v);
            drop
        })
        .collect()
}

/// A tera instance with the bindings' filters and the `claim` function.
pub fn tera() -> tera::Tera {
    let mut tera = tera::Tera::default();
    tera.autoescape_on(vec![]);
    // Tera's `range`, bounded: every list it makes counts against one budget for the
    // whole instance, so no loop nest can run for minutes or exhaust memory.
    let budget = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(RANGE_BUDGET));
    tera.register_function("range", move |a: &Args| {
        let whole = |name: &str, default: Option<i64>| -> tera::Result<i64> {
            match a.get(name) {
                Some(v) => v.as_i64().ok_or_else(|| {
                    tera::Error::msg(format!("`range`: `{name}=` must be a whole number, not {v}"))
                }),
                None => default.ok_or_else(|| tera::Error::msg("`range` needs `end=`")),
            }
        };
        let (start, end, step) = (whole("start", Some(0))?, whole("end", None)?, whole("step_by", Some(1))?);
        if step <= 0 {
            return Err(tera::Error::msg("`range`: `step_by=` must be positive"));
        }
        let len = if end > start { ((end - start) as u64).div_ceil(step as u64) } else { 0 };
        let left = budget.load(std::sync::atomic::Ordering::Relaxed) as u64;
        if len > MAX_RANGE as u64 || len > left {
            return Err(tera::Error::msg(format!(
                "`range` makes lists of at most {MAX_RANGE} numbers, {RANGE_BUDGET} in all for one page, and this one would have {len}; loop over the data instead"
            )));
        }
        budget.fetch_sub(len as usize, std::sync::atomic::Ordering::Relaxed);
        Ok(json!((0..len as i64).map(|i| start + i * step).collect::<Vec<i64>>()))
    });
    tera.register_filter("pct", |v: &Value, a: &Args| {
        Ok(Value::String(pct(want_number("pct", v)? * scale(a)?, digits(a, 1)?)))
    });
    tera.register_filter("num", |v: &Value, a: &Args| {
        Ok(Value::String(fixed(want_number("num", v)? * scale(a)?, digits(a, 3)?)))
    });
    // Scientific notation with `digits` significant digits: `2.725e-1`, `1.8e-15`.
    tera.register_filter("sci", |v: &Value, a: &Args| {
        let d = digits(a, 3)?.max(1);
        Ok(Value::String(format!("{:.*e}", d - 1, want_number("sci", v)? * scale(a)?)))
    });
    tera.register_filter("signed", |v: &Value, a: &Args| {
        Ok(Value::String(signed(want_number("signed", v)? * scale(a)?, digits(a, 3)?)))
    });
    tera.register_filter("ci", |v: &Value, a: &Args| {
        let ([lo, hi], d, s) = (want_pair("ci", v)?, digits(a, 3)?, scale(a)?);
        Ok(Value::String(format!("[{}, {}]", fixed(lo * s, d), fixed(hi * s, d))))
    });
    tera.register_filter("ci_pct", |v: &Value, a: &Args| {
        let ([lo, hi], d) = (want_pair("ci_pct", v)?, digits(a, 1)?);
        Ok(Value::String(format!("[{}, {}]", pct(lo, d), pct(hi, d))))
    });
    tera.register_filter("signed_ci", |v: &Value, a: &Args| {
        let ([lo, hi], d, s) = (want_pair("signed_ci", v)?, digits(a, 3)?, scale(a)?);
        Ok(Value::String(format!("[{}, {}]", signed(lo * s, d), signed(hi * s, d))))
    });
    tera.register_filter("min", |v: &Value, a: &Args| {
        let values = numbers_of("min", v, a)?;
        Ok(json!(values[arg_best(&values, |x, best| x < best)]))
    });
    tera.register_filter("max", |v: &Value, a: &Args| {
        let values = numbers_of("max", v, a)?;
        Ok(json!(values[arg_best(&values, |x, best| x > best)]))
    });
    tera.register_filter("sum", |v: &Value, a: &Args| {
        Ok(json!(numbers_of("sum", v, a)?.iter().sum::<f64>()))
    });
    tera.register_filter("argmax", |v: &Value, a: &Args| {
        Ok(json!(arg_best(&numbers_of("argmax", v, a)?, |x, best| x > best)))
    });
    tera.register_filter("argmin", |v: &Value, a: &Args| {
        Ok(json!(arg_best(&numbers_of("argmin", v, a)?, |x, best| x < best)))
    });
    tera.register_filter("all", |v: &Value, a: &Args| {
        Ok(json!(bools_of("all", v, a)?.iter().all(|&b| b)))
    });
    tera.register_filter("any", |v: &Value, a: &Args| {
        Ok(json!(bools_of("any", v, a)?.iter().any(|&b| b)))
    });
    tera.register_filter("drops", |v: &Value, a: &Args| {
        Ok(json!(drops(&numbers_of("drops", v, a)?)))
    });
    tera.register_filter("pad", |v: &Value, a: &Args| {
        let text = match v {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        let width =
            a.get("width").and_then(Value::as_u64).ok_or_else(|| {
                tera::Error::msg("`pad` needs `width=` a whole number of characters")
            })? as usize;
        if width > MAX_PAD {
            return Err(tera::Error::msg(format!(
                "`pad` pads to at most {MAX_PAD} characters, and `width={width}` asks for more"
            )));
        }
        let right = a.get("right").and_then(Value::as_bool).unwrap_or(false);
        Ok(Value::String(if right { format!("{text:>width$}") } else { format!("{text:<width$}") }))
    });
    tera.register_filter("kn", |v: &Value, _: &Args| {
        let (k, n) = (get(v, "k").and_then(Value::as_u64), get(v, "n").and_then(Value::as_u64));
        match (k, n) {
            (Some(k), Some(n)) => Ok(Value::String(format!("{k}/{n}"))),
            _ => {
                Err(missing(format!("`kn` needs an object with `k` and `n`, and the value is {v}")))
            }
        }
    });
    tera.register_filter("minutes", |v: &Value, a: &Args| {
        if v.as_str() == Some("") {
            return Err(Signal::Pending.raise());
        }
        let m = want_number("minutes", v)?;
        Ok(Value::String(format!("{} min", fixed(m, digits(a, 1)?))))
    });
    // A number declared on purpose: `{{ "95%" | lit }}` prints it as it stands, and the
    // typed-number check knows it was meant.
    tera.register_filter("lit", |v: &Value, _: &Args| match v {
        Value::String(_) | Value::Number(_) => Ok(v.clone()),
        other => {
            Err(tera::Error::msg(format!("`lit` declares a literal string or number, not {other}")))
        }
    });
    tera.register_function("claim", |a: &Args| {
        let text = a.get("text").and_then(Value::as_str).ok_or_else(|| {
            tera::Error::msg("`claim` needs `text=\"...\"`, the sentence it states")
        })?;
        match a.get("holds") {
            // The sentence is typed by hand: outside the print's bound marks, so the
            // typed-number check reads it like the prose around it.
            Some(Value::Bool(true)) => Ok(Value::String(format!(
                "{}{text}{}",
                crate::prose::markers::BOUND.close,
                crate::prose::markers::BOUND.open
            ))),
            Some(Value::Bool(false)) => Err(Signal::FalseClaim(text.to_string()).raise()),
            other => Err(tera::Error::msg(format!(
                "`claim` needs `holds=` a true-or-false expression over the data, and it is {}",
                other.map_or("missing".to_string(), Value::to_string)
            ))),
        }
    });
    tera
}

/// `tera` with a `claim` that never fails: it writes its sentence as `claim` does, then
/// whether `holds=` was true ([`HOLDS`] or [`HOLDS_NOT`], in the print's marks), so a
/// rendering from perturbed records can be compared claim by claim.
///
/// [`HOLDS`]: crate::prose::markers::HOLDS
/// [`HOLDS_NOT`]: crate::prose::markers::HOLDS_NOT
pub fn observe_claims(tera: &mut tera::Tera) {
    use crate::prose::markers::{BOUND, HOLDS, HOLDS_NOT};
    tera.register_function("claim", |a: &Args| {
        let text = a.get("text").and_then(Value::as_str).unwrap_or_default();
        let holds = match a.get("holds") {
            Some(Value::Bool(true)) => HOLDS,
            Some(Value::Bool(false)) => HOLDS_NOT,
            _ => return Err(tera::Error::msg("`claim` needs `holds=`")),
        };
        Ok(Value::String(format!("{}{text}{}{holds}", BOUND.close, BOUND.open)))
    });
}

/// The widest `pad` may make a value.
const MAX_PAD: usize = 1_000;

/// The longest list one `range` may make.
const MAX_RANGE: usize = 10_000;

/// How many numbers all of one tera instance's `range` calls may make together.
const RANGE_BUDGET: usize = 200_000;

/// The name in tera's "Variable `NAME` not found" message, if that is the error.
fn undefined_name(message: &str) -> Option<String> {
    let at = message.find("Variable `")? + "Variable `".len();
    let rest = &message[at..];
    let name = &rest[..rest.find('`')?];
    rest[rest.find('`')?..].contains("not found").then(|| name.to_string())
}

/// The first segment of a dotted / indexed name: `seed0` of `seed0.points[1]`.
fn root_of(name: &str) -> &str {
    name.split(['.', '[']).next().unwrap_or(name)
}

fn is_data_name(root: &str) -> bool {
    DATA_NAMES.contains(&root)
        || root
            .strip_prefix("seed")
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// Classify tera's error for `expression`; `None` when the expression only has a value
/// inside its block (it names a loop or `set` variable).
pub fn classify(error: &tera::Error, expression: &str, data: &Data) -> Option<Problem> {
    let expression = expression.to_string();
    match Signal::of(error) {
        Some(Signal::FalseClaim(text)) => return Some(Problem::FalseClaim { text: text.clone() }),
        Some(Signal::Pending) => return Some(Problem::Pending { expression }),
        Some(Signal::Missing(reason)) => {
            return Some(Problem::Missing { expression, reason: reason.clone() })
        }
        None => {}
    }
    let message = &prose::error_chain(error);
    if let Some(name) = undefined_name(message) {
        let root = root_of(&name);
        let defined = data.context.contains_key(root);
        if root == "meta" || (!defined && !is_data_name(root)) {
            // `meta` is not a measurement; an unknown name may be a loop variable.
            return (root == "meta").then(|| Problem::Template { message: message.clone() });
        }
        let seeds = if data.seeds.is_empty() {
            "the chapter has no measured records".to_string()
        } else {
            let list: Vec<String> = data.seeds.iter().map(u64::to_string).collect();
            format!("records exist for seeds {}", list.join(", "))
        };
        let reason = if let Some(rest) = name.strip_prefix("experiments.") {
            let experiment = root_of(rest);
            if meta_has_experiment(data, experiment) {
                format!("experiment `{experiment}` has no record for `{name}`; run `cargo xtask measure ID --experiment {experiment}`")
            } else {
                format!("meta.yaml declares no experiment `{experiment}`")
            }
        } else if defined {
            format!("no record has `{name}`")
        } else if root.starts_with("seed") && root != "seeds" {
            format!("there is no record for {root} ({seeds})")
        } else {
            format!("`{root}` needs measured records ({seeds})")
        };
        return Some(Problem::Missing { expression, reason });
    }
    Some(Problem::Template { message: message.clone() })
}

fn meta_has_experiment(data: &Data, name: &str) -> bool {
    data.context.get("experiments").and_then(|e| e.get(name)).is_some()
}

/// One problem of the prose's data bindings, with its place.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Located {
    /// 1-based line in the prose.
    pub line: usize,
    /// 1-based column.
    pub column: Option<usize>,
    /// What is wrong.
    pub problem: Problem,
}

/// Whether `name` is one the tool provides (the data, `meta`), which the prose may not
/// rebind.
fn is_provided(name: &str) -> bool {
    name == "meta" || is_data_name(name) || name == "claim"
}

/// The identifiers of a tera expression (words outside strings, not keywords or filter,
/// function and argument names).
fn identifiers(expr: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut chars = expr.char_indices().peekable();
    let mut after_pipe = false;
    while let Some((i, c)) = chars.next() {
        match c {
            '"' | '\'' | '`' => {
                for (_, d) in chars.by_ref() {
                    if d == c {
                        break;
                    }
                }
            }
            '|' => after_pipe = true,
            c if c.is_ascii_alphabetic() || c == '_' => {
                let mut end = i + c.len_utf8();
                while let Some(&(j, d)) = chars.peek() {
                    if d.is_ascii_alphanumeric() || d == '_' {
                        end = j + d.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                let word = &expr[i..end];
                let rest = expr[end..].trim_start();
                let is_arg_name = rest.starts_with('=') && !rest.starts_with("==");
                let is_call = rest.starts_with('(');
                let after_dot = expr[..i].trim_end().ends_with('.');
                let keyword = matches!(
                    word,
                    "and" | "or" | "not" | "in" | "is" | "true" | "false" | "True" | "False"
                );
                if !(keyword || is_arg_name || is_call || after_dot || after_pipe) {
                    out.push(word.to_string());
                }
                after_pipe = false;
            }
            c if !c.is_whitespace() => after_pipe = false,
            _ => {}
        }
    }
    out
}

/// The text of the `holds=` argument of a `claim(...)` call in `expr`, if any.
fn holds_of(expr: &str) -> Option<&str> {
    let call = expr.find("claim(")?;
    let at = expr[call..].find("holds")? + call + "holds".len();
    let rest = expr[at..].trim_start().strip_prefix('=')?;
    // Up to the call's closing bracket, or a following `text=` argument.
    let mut depth = 0i32;
    let mut end = rest.len();
    let mut quote: Option<char> = None;
    for (i, c) in rest.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'' | '`') => quote = Some(c),
            (None, '(' | '[') => depth += 1,
            (None, ')' | ']') if depth == 0 => {
                end = i;
                break;
            }
            (None, ')' | ']') => depth -= 1,
            (None, ',') if depth == 0 => {
                end = i;
                break;
            }
            _ => {}
        }
    }
    Some(rest[..end].trim())
}

/// Misuses of the data in the prose's expressions: a `set` of a provided name, and a
/// claim whose `holds=` names no measured data (directly, or through a name the prose
/// set from it) or is `... or true`.
fn misuses(prose: &Prose) -> Vec<Located> {
    let mut out = Vec::new();
    // Names the prose sets, and whether their value comes from the data.
    let mut from_data: BTreeMap<String, bool> = BTreeMap::new();
    let depends = |expr: &str, from_data: &BTreeMap<String, bool>| {
        identifiers(expr).iter().any(|w| {
            let root = root_of(w);
            is_data_name(root) || from_data.get(root).copied().unwrap_or(true)
        })
    };
    for expr in prose.expressions() {
        let at = |message: String| Located {
            line: expr.line,
            column: Some(expr.column),
            problem: Problem::Misuse { message },
        };
        match expr.kind {
            ExpressionKind::Tag => {
                let inner = expr.inner.as_str();
                let Some(rest) =
                    inner.strip_prefix("set_global ").or_else(|| inner.strip_prefix("set "))
                else {
                    continue;
                };
                let Some((name, value)) = rest.split_once('=') else { continue };
                let name = name.trim();
                if is_provided(name) {
                    out.push(at(format!(
                        "`{{% {inner} %}}` rebinds `{name}`, a name the tool provides, so later expressions would show other numbers under its name; set a name of your own"
                    )));
                }
                let value_from_data = depends(value, &from_data);
                let literal = value.trim().trim_matches(['"', '\'', '`']);
                if !value_from_data && !crate::prose::numbers::scan(literal).is_empty() {
                    out.push(at(format!(
                        "`{{% {inner} %}}` sets `{name}` to a number typed by hand, which would print as if it came from the records; bind it to the data, or print the number with `{{{{ \"...\" | lit }}}}`"
                    )));
                }
                from_data.insert(name.to_string(), value_from_data);
            }
            ExpressionKind::Print => {
                if let Some(message) = literal_print(&expr.inner, |e| depends(e, &from_data)) {
                    out.push(at(message));
                }
                let Some(holds) = holds_of(&expr.inner) else { continue };
                let squashed: String = holds.split_whitespace().collect::<Vec<_>>().join(" ");
                let tautology = squashed.starts_with("true or ")
                    || squashed.ends_with(" or true")
                    || squashed.contains(" or true ")
                    || squashed.starts_with("not false");
                if tautology || !depends(holds, &from_data) {
                    out.push(at(format!(
                        "the claim's `holds={holds}` does not depend on the measured data, so it cannot fail; write `holds=` as a test of the records (e.g. `seed0.rate > 0.5`)"
                    )));
                }
            }
            ExpressionKind::Comment => {}
        }
    }
    out
}

/// Why the print expression `inner` shows a number computed from a literal (`{{ "7.0%" }}`,
/// `{{ 0.07 | pct }}`, or a name set from one), when it does: a print outside the records
/// that the typed-number check would otherwise take for data. `{{ "95%" | lit }}` declares
/// a literal on purpose. `depends` says whether an expression reads the data.
pub fn literal_print(inner: &str, depends: impl Fn(&str) -> bool) -> Option<String> {
    const NUMBER_FILTERS: [&str; 9] =
        ["pct", "num", "signed", "ci", "ci_pct", "signed_ci", "minutes", "kn", "sci"];
    let parts: Vec<&str> = inner.split('|').map(str::trim).collect();
    if parts.len() == 2 && parts[1] == "lit" {
        return None;
    }
    if depends(inner) {
        return None;
    }
    let head = parts[0].trim_matches(['"', '\'', '`']);
    let formats_a_number = parts[1..].iter().any(|f| {
        let name = f.split('(').next().unwrap_or("").trim();
        NUMBER_FILTERS.contains(&name)
    });
    let shows_number = formats_a_number || !crate::prose::numbers::scan(head).is_empty();
    shows_number.then(|| {
        format!(
            "`{{{{ {inner} }}}}` prints a number computed from a literal, not from the records; print the measured value, or declare a number you mean as written with `{{{{ \"...\" | lit }}}}`"
        )
    })
}

/// Whether `expr` names anything at all (a variable, a function), beyond literals and
/// filters.
pub fn names_anything(expr: &str) -> bool {
    !identifiers(expr).is_empty()
}

/// Evaluate the `set` tag `inner` (`set NAME = EXPR`) in `context` and bind NAME there;
/// false when it does not evaluate (its value is then not bound).
fn set_into(tera: &mut tera::Tera, inner: &str, context: &mut tera::Context) -> bool {
    let rest = inner.strip_prefix("set_global ").or_else(|| inner.strip_prefix("set "));
    let Some((name, value)) = rest.and_then(|r| r.split_once('=')) else { return false };
    let name = name.trim();
    if !name.chars().all(|c| c.is_alphanumeric() || c == '_') || name.is_empty() {
        return false;
    }
    // Tera reads a filter chain only at the end of an expression: the value is set
    // first, then printed as JSON.
    let probe = format!(
        "{{% set chapterkit_value = {} %}}{{{{ chapterkit_value | json_encode() | safe }}}}",
        value.trim()
    );
    let Ok(json) = tera.render_str(&probe, context) else { return false };
    match serde_json::from_str::<Value>(&json) {
        Ok(value) => {
            context.insert(name, &value);
            true
        }
        Err(_) => false,
    }
}

/// The `set`s at the top level of a prose, read in order with its expressions: each is
/// evaluated once into a context of each data the prose is rendered with, so a later
/// expression sees their values without running them again (running them before each
/// would make a page of many sets quadratic). A set that does not evaluate alone makes
/// every later render run the sets again, as they stand, before its template.
pub struct TopLevelSets {
    /// The data's contexts, as given.
    bases: Vec<tera::Context>,
    /// The same, with the sets read so far bound.
    contexts: Vec<tera::Context>,
    /// The sets read so far, as written.
    text: String,
    exact: bool,
    depth: usize,
}

impl TopLevelSets {
    pub fn new(contexts: Vec<tera::Context>) -> TopLevelSets {
        let bases = contexts.clone();
        TopLevelSets { bases, contexts, text: String::new(), exact: true, depth: 0 }
    }

    /// Read the next expression of the prose (`text` as written): a block tag opens or
    /// closes a level, a set at the top level is bound.
    pub fn read(&mut self, tera: &mut tera::Tera, expr: &Expression, text: &str) {
        if expr.kind != ExpressionKind::Tag {
            return;
        }
        match expr.inner.split_whitespace().next().unwrap_or("") {
            "for" | "if" | "macro" | "block" | "filter" | "raw" => self.depth += 1,
            w if w.starts_with("end") => self.depth = self.depth.saturating_sub(1),
            "set" | "set_global" if self.depth == 0 => {
                self.text.push_str(text);
                for context in &mut self.contexts {
                    self.exact &= set_into(tera, &expr.inner, context);
                }
            }
            _ => {}
        }
    }

    /// How many blocks are open where the last expression read is.
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// `template` rendered with the `i`-th data and the sets read so far.
    pub fn render(&self, tera: &mut tera::Tera, i: usize, template: &str) -> tera::Result<String> {
        if self.exact {
            tera.render_str(template, &self.contexts[i])
        } else {
            tera.render_str(&format!("{}{template}", self.text), &self.bases[i])
        }
    }
}

/// Render `prose` with `data`: the expanded markdown, each print's output between
/// [`prose::BOUND_OPEN`] and [`prose::BOUND_CLOSE`], when every expression renders, and
/// every problem found. Each `{{ ... }}` is first evaluated on its own, so each problem
/// carries its expression's line; then the whole prose is rendered (blocks included).
pub fn expand(prose: &Prose, data: &Data, tera: &mut tera::Tera) -> (Option<String>, Vec<Located>) {
    let mut problems = misuses(prose);
    // The `set`s at the top level before an expression hold for it, so a name the prose
    // sets once has its value in every later expression: each is evaluated once, in
    // order, into the context the later expressions see (not re-run before each, which
    // would make a page of many sets quadratic).
    let mut sets = TopLevelSets::new(vec![data.context.clone()]);
    for expr in prose.expressions() {
        let text = &prose.source[expr.span.clone()];
        sets.read(tera, &expr, text);
        if expr.kind != ExpressionKind::Print {
            continue;
        }
        if let Err(e) = sets.render(tera, 0, text) {
            if let Some(problem) = classify(&e, &expr.inner, data) {
                problems.push(Located { line: expr.line, column: Some(expr.column), problem });
            }
        }
    }
    match prose.render_marked(tera, &data.context) {
        Ok(text) if problems.is_empty() => (Some(text), problems),
        Ok(_) => (None, problems),
        Err(e) => {
            if problems.is_empty() {
                let (line, problem) = match e {
                    prose::RenderError::Prose { line, message } => {
                        (line, Problem::Template { message })
                    }
                    prose::RenderError::Render { line, error } => (
                        line,
                        classify(&error, "", data)
                            .unwrap_or(Problem::Template { message: prose::error_chain(&error) }),
                    ),
                };
                problems.push(Located { line, column: None, problem });
            }
            (None, problems)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::measured::Provenance;
    use std::path::Path;

    fn record(seed: u64, ks: &[u64]) -> Record {
        let points: Vec<Value> = ks
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                let rate = k as f64 / 200.0;
                let diff = (i > 0).then(|| rate - ks[0] as f64 / 200.0);
                json!({"label": if i == 0 { "base".to_string() } else { format!("step {i}") },
                       "k": k, "n": 200, "rate": rate, "wilson": [rate - 0.01, rate + 0.01],
                       "val_k": k + 1, "val_n": 200, "frames": 1000 * (i + 1),
                       "diff": diff, "diff_ci": diff.map(|d| [d - 0.05, d + 0.05]),
                       "significant": diff.map(|d| d - 0.05 > 0.0),
                       "adjusted_ci": diff.map(|d| [d - 0.07, d + 0.07]),
                       "adjusted_significant": diff.map(|d| d - 0.07 > 0.0)})
            })
            .collect();
        let metrics = json!({"config": {"seed": seed}, "points": points, "z_value": 2.4977,
                             "best_on_test": 2, "best_on_val": 2});
        let code = crate::measurement::code::CodeFingerprint {
            fingerprint: String::new(),
            files: BTreeMap::new(),
            regions: BTreeMap::new(),
            dependencies: BTreeMap::new(),
            config: String::new(),
        };
        Record {
            schema: 1,
            chapter: "ch".into(),
            seed,
            metrics,
            provenance: Provenance {
                code,
                command: String::new(),
                rustc: String::new(),
                target: String::new(),
                cpu: String::new(),
                cores: 2,
                date: "2026-01-01".into(),
                commit: "unknown".into(),
                dirty: true,
                wall_seconds: 1.0,
                timings: json!({}),
                kept: BTreeMap::new(),
            },
        }
    }

    fn data() -> Data {
        let meta = crate::tree::chapter::parse_meta(
            Path::new("meta.yaml"),
            b"id: ch\ntitle: T\nartifact: a.rs\nobjectives: []\ndefault_seed: 1\n",
        )
        .unwrap();
        let views: BTreeMap<u64, Value> = [(0, &[10, 40, 60, 50][..]), (1, &[12, 30, 70, 70][..])]
            .iter()
            .map(|(s, ks)| (*s, view(&record(*s, ks))))
            .collect();
        Data::new(&meta, &views, &BTreeMap::new(), &[])
    }

    fn render(src: &str) -> (Option<String>, Vec<Located>) {
        let prose = prose::parse(Path::new("chapter.md"), src.as_bytes()).unwrap();
        let (text, problems) = expand(&prose, &data(), &mut tera());
        (text.as_deref().map(prose::unmark), problems)
    }

    fn one(src: &str) -> String {
        render(src).0.unwrap_or_else(|| panic!("{:?}", render(src).1))
    }

    #[test]
    fn a_view_is_the_metrics_with_seed_and_provenance_and_nothing_derived() {
        assert_eq!(one("{{ seed0.best_on_val }} {{ seed1.points | length }}"), "2 4");
        assert_eq!(one("{{ default.seed }} {{ seeds | length }} {{ n_records }}"), "1 2 2");
        assert_eq!(one("{{ seed0.provenance.date }}"), "2026-01-01");
        let (_, problems) = render("{{ seed0.peak }}\n");
        assert!(matches!(problems[0].problem, Problem::Missing { .. }), "{problems:?}");
    }

    #[test]
    fn list_filters_compute_what_a_chapter_derives() {
        assert_eq!(one("{{ seed0.points | argmax(attribute=\"k\") }}"), "2");
        assert_eq!(
            one("{{ seed1.points | argmax(attribute=\"k\") }}"),
            "2",
            "ties go to the earlier"
        );
        assert_eq!(one("{{ seed0.points | argmin(attribute=\"rate\") }}"), "0");
        assert_eq!(
            one("{{ seed0.points | drops(attribute=\"rate\") | join(sep=\",\") }}"),
            "false,false,false,true"
        );
        assert_eq!(one("{{ seeds | map(attribute=\"points\") | length }}"), "2");
        assert_eq!(
            one("{% set r = [seed0.points.0.rate, seed1.points.0.rate] %}{{ r | min }} {{ r | max }} {{ r | sum | num(digits=2) }}"),
            "0.05 0.06 0.11"
        );
        assert_eq!(
            one("{{ [true, true] | all }} {{ [false, true] | any }} {{ [false] | any }}"),
            "true true false"
        );
        assert_eq!(
            one("{{ \"ab\" | pad(width=4) }}|{{ 7 | pad(width=3, right=true) }}"),
            "ab  |  7"
        );
        let (_, problems) = render("{{ seed0.points | max(attribute=\"nope\") }}\n");
        assert!(matches!(problems[0].problem, Problem::Missing { .. }), "{problems:?}");
    }

    #[test]
    fn top_level_sets_are_seen_by_later_expressions() {
        let src = "{% set base = seed0.points | first %}\n\n{{ claim(text=\"the base is low\", holds=base.rate < 0.5) }}\n";
        assert_eq!(one(src).trim(), "the base is low");
    }

    #[test]
    fn filters_format_numbers() {
        // The filters alone (in the prose, a number computed from a literal is a misuse).
        let filtered = |src: &str| tera().render_str(src, &tera::Context::new()).unwrap();
        assert_eq!(filtered("{{ 0.05 | pct }}"), "5.0%");
        assert_eq!(filtered("{{ 0.0644 | num }}"), "0.064");
        assert_eq!(filtered("{{ 0.064 | signed }} {{ -0.01 | signed(digits=2) }}"), "+0.064 -0.01");
        assert_eq!(filtered("{{ [0.027, 0.09] | ci }}"), "[0.027, 0.090]");
        assert_eq!(filtered("{{ [0.027, 0.09] | ci_pct }}"), "[2.7%, 9.0%]");
        assert_eq!(filtered("{{ [0.064, 0.188] | signed_ci }}"), "[+0.064, +0.188]");
        assert_eq!(filtered("{{ 0.26 | signed(digits=1, scale=100) }}"), "+26.0");
        assert_eq!(
            filtered("{{ [0.188, -0.0001] | signed_ci(digits=1, scale=100) }}"),
            "[+18.8, +0.0]"
        );
        assert_eq!(filtered("{{ 2.345 | minutes }}"), "2.3 min");
        assert_eq!(fixed(-0.0001, 3), "0.000");
        assert_eq!(signed(-0.0001, 3), "+0.000");
    }

    #[test]
    fn a_print_computed_from_a_literal_is_a_misuse_and_lit_declares_one() {
        for src in [
            "{{ 0.05 | pct }}",
            "{{ \"7.0%\" }}",
            "{% set x = 0.07 %}{{ x | pct }}",
            "{% set x = \"7.0%\" %}{{ x }}",
        ] {
            let (_, problems) = render(src);
            assert!(
                problems.iter().any(|p| matches!(&p.problem, Problem::Misuse { message } if message.contains("from a literal") || message.contains("typed by hand"))),
                "{src}: {problems:?}"
            );
        }
        assert_eq!(one("{{ \"95%\" | lit }} and {{ 3 }}"), "95% and 3");
        assert_eq!(one("{{ seed0.points.0.rate | pct }}"), "5.0%");
    }

    #[test]
    fn claims_render_when_true_and_fail_naming_the_text_when_false() {
        assert_eq!(
            one("{{ claim(text=\"the gain is **real**\", holds=seed0.points.2.significant) }}"),
            "the gain is **real**"
        );
        let (out, problems) =
            render("Fine.\n\n{{ claim(text=\"the base beats step 2\", holds=seed0.points.0.rate > seed0.points.2.rate) }}\n");
        assert!(out.is_none());
        assert_eq!(problems.len(), 1);
        assert_eq!(problems[0].line, 3);
        assert_eq!(
            problems[0].problem,
            Problem::FalseClaim { text: "the base beats step 2".into() }
        );
    }

    #[test]
    fn missing_seeds_and_fields_are_missing_measurements_at_their_line() {
        let (_, problems) = render("a {{ seed0.points.0.rate }}\n\nb {{ seed7.points.0.rate | pct }}\n\nc {{ seed0.points.0.nope }}\n\nd {{ seed0.points.0.diff | signed }}\n");
        let lines: Vec<usize> = problems.iter().map(|p| p.line).collect();
        assert_eq!(lines, vec![3, 5, 7], "{problems:?}");
        assert!(
            problems.iter().all(|p| matches!(p.problem, Problem::Missing { .. })),
            "{problems:?}"
        );
        let Problem::Missing { reason, .. } = &problems[0].problem else { unreachable!() };
        assert!(reason.contains("seed7") && reason.contains("0, 1"), "{reason}");
    }

    #[test]
    fn loop_variables_are_evaluated_in_their_block() {
        let src = "{% for s in seeds %}{{ s.seed }}:{{ s.points.0 | kn }} {% endfor %}\n";
        assert_eq!(one(src), "0:10/200 1:12/200 \n");
        let (_, problems) = render("{% for s in seeds %}{{ s.nope | pct }}{% endfor %}\n");
        assert_eq!(problems.len(), 1, "{problems:?}");
    }

    #[test]
    fn meta_errors_stay_template_errors() {
        let (_, problems) = render("x\n\n{{ meta.nope }}\n");
        assert!(matches!(problems[0].problem, Problem::Template { .. }), "{problems:?}");
        assert_eq!(problems[0].line, 3);
    }

    #[test]
    fn claims_that_cannot_fail_and_rebound_names_are_misuses() {
        let misuse = |src: &str| {
            render(src)
                .1
                .into_iter()
                .filter(|p| matches!(p.problem, Problem::Misuse { .. }))
                .map(|p| p.line)
                .collect::<Vec<_>>()
        };
        assert_eq!(misuse("{{ claim(text=\"a\", holds=true) }}\n"), vec![1]);
        assert_eq!(
            misuse("{{ claim(text=\"a\", holds=seed0.best_on_val > 0 or true) }}\n"),
            vec![1]
        );
        assert_eq!(misuse("{% set x = 3 > 2 %}\n{{ claim(text=\"a\", holds=x) }}\n"), vec![2]);
        assert_eq!(misuse("{% set seed0 = seed1 %}\n"), vec![1]);
        assert_eq!(misuse("{% set_global default = 1 %}\n"), vec![1]);
        // Data, directly or through a name set from it, is fine; so are loop variables.
        assert!(misuse("{{ claim(text=\"a\", holds=seed0.best_on_val > 1) }}\n").is_empty());
        assert!(misuse(
            "{% set p = seed0.points %}{{ claim(text=\"a\", holds=p | length > 1) }}\n"
        )
        .is_empty());
        assert!(misuse(
            "{% for s in seeds %}{{ claim(text=\"a\", holds=s.seed >= 0) }}{% endfor %}\n"
        )
        .is_empty());
    }

    #[test]
    fn quantities_name_their_bindings() {
        let data = data();
        let paths: Vec<&str> = data.quantities.iter().map(|q| q.path.as_str()).collect();
        assert!(paths.contains(&"seed0.points[0].rate"), "{paths:?}");
        assert!(paths.contains(&"seed0.points[0].wilson"), "{paths:?}");
        assert!(paths.contains(&"seed1.z_value"), "{paths:?}");
        assert!(!paths.iter().any(|p| p.contains("provenance")), "{paths:?}");
        let count = data
            .quantities
            .iter()
            .find(|q| matches!(&q.value, QuantityValue::Count { k: 11, n: 200, fields: Some(_) }));
        assert_eq!(count.map(|q| q.path.as_str()), Some("seed0.points[0]"), "val_k/val_n");
        let bz = data.quantities.iter().find(|q| q.path == "seed1.z_value");
        assert!(matches!(bz.map(|q| &q.value), Some(QuantityValue::Number(_))));
    }
}
