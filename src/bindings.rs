//! Data bindings: the prose's tera context, built from the chapter's measured records and
//! its rows of the wall-clock ledger, with the number filters and the checked-claim
//! function; and the prose's expressions evaluated one at a time, so every problem has
//! its own line.
//!
//! The context (names are part of the prose's contract):
//!
//! - `seeds`: every record's *view*, sorted by seed; `seed0`, `seed1`, …: each seed's
//!   view; `default`: the view of `meta.default_seed` (0 when unset).
//! - A view is the record's metrics plus `seed`, `rounds` (each round also has `index`
//!   and `regressing`: its test rate is below the best of the rounds before it), `bc`
//!   (round 0), `best` (round `best_on_test`), `best_val` (round `best_on_val`), `peak`
//!   (index of the DAgger round with the most test successes; ties go to the earlier),
//!   `last`, `peak_beats_last` (peak's rate minus last's), `config`, `provenance`.
//! - `bands`: `{bc_rate, best_rate, best_val_rate, diff, peak}`, each `{min, max}` across
//!   seeds (`diff` is the validation-selected round's gain over BC);
//!   `all_significant` (every seed's `best_val` is significant),
//!   `all_bonferroni_significant` (every seed's `best`), `n_records`.
//! - `wallclock`: this chapter's ledger rows `{tier, wallclock_min, config_hash, commit,
//!   date, status}` (`wallclock_min` is a number, empty for PENDING rows); `meta`.
//!
//! Filters: `pct`, `num`, `signed`, `ci`, `ci_pct`, `signed_ci` (each with `digits`),
//! `kn`, `minutes`. The function `claim(text=..., holds=...)` renders `text` when `holds`
//! is true and fails naming the claim when it is false.
//!
//! Entry points: [`view`] (one record), [`Data::new`] (the context), [`expand`].

use std::collections::{BTreeMap, HashMap};

use serde_json::{json, Map, Value};

use crate::chapter::Meta;
use crate::ledger::{Row, Status};
use crate::measured::Record;
use crate::prose::{self, ExpressionKind, Prose};

/// Marks a false claim inside tera's error chain: MARK + text + MARK.
const FALSE_CLAIM: &str = "\u{1}false-claim\u{1}";
/// Marks a value a filter needed but the data does not have.
const MISSING: &str = "\u{1}missing\u{1}";
/// Marks a wall-clock figure of a PENDING ledger row.
const PENDING: &str = "\u{1}pending\u{1}";

/// The context's names that hold measured data (an undefined one is a missing
/// measurement, not a template error).
const DATA_NAMES: [&str; 8] = [
    "seeds",
    "default",
    "bands",
    "all_significant",
    "all_bonferroni_significant",
    "n_records",
    "wallclock",
    "seed",
];

/// A measured number the prose could show, and the binding that shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The number.
    pub value: QuantityValue,
    /// The tera expression of the value, e.g. `seed0.bc.rate` or `seed0.bc.wilson` (for
    /// a bound of an interval, the interval).
    pub path: String,
    /// Whether `path` is an interval (`[lo, hi]`) of which the value is one bound.
    pub interval: bool,
}

/// The kinds of measured number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QuantityValue {
    /// A rate, an interval bound or a difference of rates: shown as a decimal or a
    /// percentage.
    Fraction(f64),
    /// Any other measured decimal (e.g. the Bonferroni z).
    Number(f64),
    /// Successes out of trials: `k/n`. `test` is false for the validation split.
    Count {
        /// Successes.
        k: u64,
        /// Trials.
        n: u64,
        /// Test split (true) or validation split (false).
        test: bool,
    },
}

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

/// The view of one record (see the module docs), or what is missing from its metrics.
pub fn view(record: &Record) -> Result<Value, String> {
    let Value::Object(metrics) = &record.metrics else {
        return Err("`metrics` is not an object".to_string());
    };
    let mut out: Map<String, Value> = metrics.clone();
    let rounds = metrics
        .get("rounds")
        .and_then(Value::as_array)
        .filter(|r| !r.is_empty())
        .ok_or("`metrics.rounds` is missing or empty")?;
    let mut best_before = f64::NEG_INFINITY;
    let mut views = Vec::with_capacity(rounds.len());
    for (i, round) in rounds.iter().enumerate() {
        let Value::Object(fields) = round else {
            return Err(format!("`metrics.rounds[{i}]` is not an object"));
        };
        for key in ["k", "n"] {
            if fields.get(key).and_then(Value::as_u64).is_none() {
                return Err(format!("`metrics.rounds[{i}].{key}` is not a whole number"));
            }
        }
        let rate = fields
            .get("rate")
            .and_then(number)
            .ok_or(format!("`metrics.rounds[{i}].rate` is not a number"))?;
        let mut view = fields.clone();
        view.insert("index".into(), json!(i));
        view.insert("regressing".into(), json!(i > 0 && rate < best_before));
        best_before = best_before.max(rate);
        views.push(Value::Object(view));
    }
    let index = |key: &str| -> Result<usize, String> {
        let i = metrics
            .get(key)
            .and_then(Value::as_u64)
            .ok_or(format!("`metrics.{key}` is not a round index"))?;
        let i = usize::try_from(i).unwrap_or(usize::MAX);
        if i >= views.len() {
            return Err(format!("{key} is {i}, but the record has {} rounds", views.len()));
        }
        Ok(i)
    };
    let (best, best_val) = (index("best_on_test")?, index("best_on_val")?);
    let k = |i: usize| views[i].get("k").and_then(Value::as_u64).unwrap_or(0);
    let rate = |i: usize| views[i].get("rate").and_then(number).unwrap_or(0.0);
    // The DAgger round with the most test successes; ties go to the earlier round.
    let peak = (1..views.len()).fold(None, |acc: Option<usize>, i| match acc {
        Some(p) if k(p) >= k(i) => Some(p),
        _ => Some(i),
    });
    let peak = peak.unwrap_or(0);
    let last = views.len() - 1;
    out.insert("seed".into(), json!(record.seed));
    out.insert("bc".into(), views[0].clone());
    out.insert("best".into(), views[best].clone());
    out.insert("best_val".into(), views[best_val].clone());
    out.insert("peak".into(), json!(peak));
    out.insert("last".into(), views[last].clone());
    out.insert("peak_beats_last".into(), json!(rate(peak) - rate(last)));
    out.insert("rounds".into(), Value::Array(views));
    out.insert(
        "provenance".into(),
        serde_json::to_value(&record.provenance).unwrap_or(Value::Null),
    );
    Ok(Value::Object(out))
}

/// `{min, max}` of `values` (None when there are none).
fn band(values: impl IntoIterator<Item = f64>) -> Option<Value> {
    let values: Vec<f64> = values.into_iter().collect();
    if values.is_empty() {
        return None;
    }
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(json!({"min": min, "max": max}))
}

/// The round's name in a binding: `bc`, `best_val`, `best`, `last`, or `rounds[i]`.
fn round_path(view: &Value, i: usize) -> String {
    let idx = |key: &str| view.get(key).and_then(Value::as_u64).map(|v| v as usize);
    let len = view.get("rounds").and_then(Value::as_array).map_or(0, Vec::len);
    if i == 0 {
        "bc".to_string()
    } else if idx("best_on_val") == Some(i) {
        "best_val".to_string()
    } else if idx("best_on_test") == Some(i) {
        "best".to_string()
    } else if i + 1 == len {
        "last".to_string()
    } else {
        format!("rounds[{i}]")
    }
}

impl Data {
    /// The context for `meta`'s prose from `views` (seed → view, see [`view`]) and the
    /// chapter's ledger `rows`.
    pub fn new(meta: &Meta, views: &BTreeMap<u64, Value>, rows: &[&Row]) -> Data {
        let mut context = tera::Context::new();
        context.insert("meta", meta);
        let seeds: Vec<u64> = views.keys().copied().collect();
        context.insert("seeds", &views.values().collect::<Vec<_>>());
        for (seed, view) in views {
            context.insert(format!("seed{seed}"), view);
        }
        let default_seed = meta.extra.get("default_seed").and_then(|v| v.as_u64()).unwrap_or(0);
        if let Some(view) = views.get(&default_seed) {
            context.insert("default", view);
        }
        context.insert("n_records", &views.len());
        if !views.is_empty() {
            let field = |round: &str, key: &str| {
                views.values().filter_map(|v| v.get(round)?.get(key).and_then(number)).collect()
            };
            let fields: Vec<(&str, Vec<f64>)> = vec![
                ("bc_rate", field("bc", "rate")),
                ("best_rate", field("best", "rate")),
                ("best_val_rate", field("best_val", "rate")),
                ("diff", field("best_val", "diff")),
            ];
            let mut bands = Map::new();
            for (name, values) in fields {
                if let Some(b) = band(values) {
                    bands.insert(name.to_string(), b);
                }
            }
            // Round indices stay whole numbers.
            let peaks: Vec<u64> =
                views.values().filter_map(|v| v.get("peak").and_then(Value::as_u64)).collect();
            if let (Some(min), Some(max)) = (peaks.iter().min(), peaks.iter().max()) {
                bands.insert("peak".to_string(), json!({"min": min, "max": max}));
            }
            context.insert("bands", &bands);
            let all = |round: &str, key: &str| {
                views.values().all(|v| {
                    v.get(round).and_then(|r| r.get(key)).and_then(Value::as_bool) == Some(true)
                })
            };
            context.insert("all_significant", &all("best_val", "significant"));
            context.insert("all_bonferroni_significant", &all("best", "bonferroni_significant"));
        }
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

        let mut quantities = Vec::new();
        for (seed, view) in views {
            let rounds = view.get("rounds").and_then(Value::as_array).cloned().unwrap_or_default();
            for (i, round) in rounds.iter().enumerate() {
                let base = format!("seed{seed}.{}", round_path(view, i));
                let mut fraction = |key: &str| {
                    if let Some(v) = round.get(key).and_then(number) {
                        quantities.push(Quantity {
                            value: QuantityValue::Fraction(v),
                            path: format!("{base}.{key}"),
                            interval: false,
                        });
                    }
                };
                fraction("rate");
                fraction("diff");
                for key in ["wilson", "diff_ci", "bonferroni_ci"] {
                    for bound in round.get(key).and_then(Value::as_array).into_iter().flatten() {
                        if let Some(v) = number(bound) {
                            quantities.push(Quantity {
                                value: QuantityValue::Fraction(v),
                                path: format!("{base}.{key}"),
                                interval: true,
                            });
                        }
                    }
                }
                let count =
                    |k: &str, n: &str| Some((round.get(k)?.as_u64()?, round.get(n)?.as_u64()?));
                if let Some((k, n)) = count("k", "n") {
                    quantities.push(Quantity {
                        value: QuantityValue::Count { k, n, test: true },
                        path: base.clone(),
                        interval: false,
                    });
                }
                if let Some((k, n)) = count("val_k", "val_n") {
                    quantities.push(Quantity {
                        value: QuantityValue::Count { k, n, test: false },
                        path: base.clone(),
                        interval: false,
                    });
                }
            }
            if let Some(v) = view.get("peak_beats_last").and_then(number) {
                quantities.push(Quantity {
                    value: QuantityValue::Fraction(v),
                    path: format!("seed{seed}.peak_beats_last"),
                    interval: false,
                });
            }
            if let Some(v) = view.get("bonferroni_z").and_then(number) {
                quantities.push(Quantity {
                    value: QuantityValue::Number(v),
                    path: format!("seed{seed}.bonferroni_z"),
                    interval: false,
                });
            }
        }
        Data { context, quantities, seeds }
    }
}

/// `v` with `digits` decimals, never `-0.0`.
pub fn fixed(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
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
    number(v).ok_or_else(|| {
        tera::Error::msg(format!("{MISSING}`{filter}` needs a number, and the value is {v}"))
    })
}

fn want_pair(filter: &str, v: &Value) -> tera::Result<[f64; 2]> {
    match v.as_array().map(Vec::as_slice) {
        Some([a, b]) => Ok([want_number(filter, a)?, want_number(filter, b)?]),
        _ => Err(tera::Error::msg(format!(
            "{MISSING}`{filter}` needs an interval [lo, hi], and the value is {v}"
        ))),
    }
}

/// A tera instance with the bindings' filters and the `claim` function.
pub fn tera() -> tera::Tera {
    let mut tera = tera::Tera::default();
    tera.autoescape_on(vec![]);
    tera.register_filter("pct", |v: &Value, a: &Args| {
        Ok(Value::String(pct(want_number("pct", v)?, digits(a, 1)?)))
    });
    tera.register_filter("num", |v: &Value, a: &Args| {
        Ok(Value::String(fixed(want_number("num", v)?, digits(a, 3)?)))
    });
    tera.register_filter("signed", |v: &Value, a: &Args| {
        Ok(Value::String(signed(want_number("signed", v)?, digits(a, 3)?)))
    });
    tera.register_filter("ci", |v: &Value, a: &Args| {
        let ([lo, hi], d) = (want_pair("ci", v)?, digits(a, 3)?);
        Ok(Value::String(format!("[{}, {}]", fixed(lo, d), fixed(hi, d))))
    });
    tera.register_filter("ci_pct", |v: &Value, a: &Args| {
        let ([lo, hi], d) = (want_pair("ci_pct", v)?, digits(a, 1)?);
        Ok(Value::String(format!("[{}, {}]", pct(lo, d), pct(hi, d))))
    });
    tera.register_filter("signed_ci", |v: &Value, a: &Args| {
        let ([lo, hi], d) = (want_pair("signed_ci", v)?, digits(a, 3)?);
        Ok(Value::String(format!("[{}, {}]", signed(lo, d), signed(hi, d))))
    });
    tera.register_filter("kn", |v: &Value, _: &Args| {
        let (k, n) = (get(v, "k").and_then(Value::as_u64), get(v, "n").and_then(Value::as_u64));
        match (k, n) {
            (Some(k), Some(n)) => Ok(Value::String(format!("{k}/{n}"))),
            _ => Err(tera::Error::msg(format!(
                "{MISSING}`kn` needs a round (with `k` and `n`), and the value is {v}"
            ))),
        }
    });
    tera.register_filter("minutes", |v: &Value, a: &Args| {
        if v.as_str() == Some("") {
            return Err(tera::Error::msg(format!("{PENDING}the ledger row is PENDING")));
        }
        let m = want_number("minutes", v)?;
        Ok(Value::String(format!("{} min", fixed(m, digits(a, 1)?))))
    });
    tera.register_function("claim", |a: &Args| {
        let text = a.get("text").and_then(Value::as_str).ok_or_else(|| {
            tera::Error::msg("`claim` needs `text=\"...\"`, the sentence it states")
        })?;
        match a.get("holds") {
            Some(Value::Bool(true)) => Ok(Value::String(text.to_string())),
            Some(Value::Bool(false)) => {
                Err(tera::Error::msg(format!("{FALSE_CLAIM}{text}{FALSE_CLAIM}")))
            }
            other => Err(tera::Error::msg(format!(
                "`claim` needs `holds=` a true-or-false expression over the data, and it is {}",
                other.map_or("missing".to_string(), Value::to_string)
            ))),
        }
    });
    tera
}

/// The name in tera's "Variable `NAME` not found" message, if that is the error.
fn undefined_name(message: &str) -> Option<String> {
    let at = message.find("Variable `")? + "Variable `".len();
    let rest = &message[at..];
    let name = &rest[..rest.find('`')?];
    rest[rest.find('`')?..].contains("not found").then(|| name.to_string())
}

/// The first segment of a dotted / indexed name: `seed0` of `seed0.bc[1]`.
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
fn classify(message: &str, expression: &str, data: &Data) -> Option<Problem> {
    let strip = |m: &str| m.replace('\u{1}', "");
    if let Some(at) = message.find(FALSE_CLAIM) {
        let rest = &message[at + FALSE_CLAIM.len()..];
        let text = rest.find(FALSE_CLAIM).map_or(rest, |end| &rest[..end]);
        return Some(Problem::FalseClaim { text: text.to_string() });
    }
    if message.contains(PENDING) {
        return Some(Problem::Pending { expression: expression.to_string() });
    }
    if let Some(at) = message.find(MISSING) {
        return Some(Problem::Missing {
            expression: expression.to_string(),
            reason: strip(&message[at..]),
        });
    }
    if let Some(name) = undefined_name(message) {
        let root = root_of(&name);
        let defined = data.context.contains_key(root);
        if root == "meta" || (!defined && !is_data_name(root)) {
            // `meta` is not a measurement; an unknown name may be a loop variable.
            return (root == "meta").then(|| Problem::Template { message: strip(message) });
        }
        let seeds = if data.seeds.is_empty() {
            "the chapter has no measured records".to_string()
        } else {
            let list: Vec<String> = data.seeds.iter().map(u64::to_string).collect();
            format!("records exist for seeds {}", list.join(", "))
        };
        let reason = if defined {
            format!("no record has `{name}`")
        } else if root.starts_with("seed") && root != "seeds" {
            format!("there is no record for {root} ({seeds})")
        } else {
            format!("`{root}` needs measured records ({seeds})")
        };
        return Some(Problem::Missing { expression: expression.to_string(), reason });
    }
    Some(Problem::Template { message: strip(message) })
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

/// Render `prose` with `data`: the expanded markdown when every expression renders, and
/// every problem found. Each `{{ ... }}` is first evaluated on its own, so each problem
/// carries its expression's line; then the whole prose is rendered (blocks included).
pub fn expand(prose: &Prose, data: &Data) -> (Option<String>, Vec<Located>) {
    let mut tera = tera();
    let mut problems = Vec::new();
    for expr in prose.expressions() {
        if expr.kind != ExpressionKind::Print {
            continue;
        }
        let text = &prose.source[expr.span.clone()];
        if let Err(e) = tera.render_str(text, &data.context) {
            let message = prose::error_chain(&e);
            if let Some(problem) = classify(&message, &expr.inner, data) {
                problems.push(Located { line: expr.line, column: Some(expr.column), problem });
            }
        }
    }
    match prose.expand_with(&mut tera, &data.context) {
        Ok(text) if problems.is_empty() => (Some(text), problems),
        Ok(_) => (None, problems),
        Err(e) => {
            if problems.is_empty() {
                let prose::ProseErrorKind::Template { message } = &e.kind else {
                    return (None, problems);
                };
                let problem = classify(message, "", data)
                    .unwrap_or(Problem::Template { message: message.replace('\u{1}', "") });
                problems.push(Located { line: e.line, column: None, problem });
            }
            (None, problems)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measured::Provenance;
    use std::path::Path;

    fn record(seed: u64, ks: &[u64]) -> Record {
        let rounds: Vec<Value> = ks
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                let rate = k as f64 / 200.0;
                let diff = (i > 0).then(|| rate - ks[0] as f64 / 200.0);
                json!({"label": if i == 0 { "BC".to_string() } else { format!("DAgger {i}") },
                       "k": k, "n": 200, "rate": rate, "wilson": [rate - 0.01, rate + 0.01],
                       "val_k": k + 1, "val_n": 200, "frames": 1000 * (i + 1),
                       "diff": diff, "diff_ci": diff.map(|d| [d - 0.05, d + 0.05]),
                       "significant": diff.map(|d| d - 0.05 > 0.0),
                       "bonferroni_ci": diff.map(|d| [d - 0.07, d + 0.07]),
                       "bonferroni_significant": diff.map(|d| d - 0.07 > 0.0)})
            })
            .collect();
        let metrics = json!({"config": {"seed": seed}, "rounds": rounds, "bonferroni_z": 2.4977,
                             "best_on_test": 2, "best_on_val": 2});
        let code = crate::code::CodeFingerprint {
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
            },
        }
    }

    fn data() -> Data {
        let meta = crate::chapter::parse_meta(
            Path::new("meta.yaml"),
            b"id: ch\ntitle: T\nartifact: a.rs\nobjectives: []\ndefault_seed: 1\n",
        )
        .unwrap();
        let views: BTreeMap<u64, Value> = [(0, &[10, 40, 60, 50][..]), (1, &[12, 30, 70, 70][..])]
            .iter()
            .map(|(s, ks)| (*s, view(&record(*s, ks)).unwrap()))
            .collect();
        Data::new(&meta, &views, &[])
    }

    fn render(src: &str) -> (Option<String>, Vec<Located>) {
        let prose = prose::parse(Path::new("chapter.md"), src.as_bytes()).unwrap();
        expand(&prose, &data())
    }

    fn one(src: &str) -> String {
        render(src).0.unwrap_or_else(|| panic!("{:?}", render(src).1))
    }

    #[test]
    fn views_derive_peak_regressions_and_aliases() {
        assert_eq!(one("{{ seed0.peak }} {{ seed1.peak }}"), "2 2");
        assert_eq!(
            one("{{ seed0.rounds[3].regressing }} {{ seed0.rounds[2].regressing }}"),
            "true false"
        );
        assert_eq!(one("{{ default.seed }} {{ seeds | length }} {{ n_records }}"), "1 2 2");
        assert_eq!(one("{{ seed0.peak_beats_last | signed(digits=3) }}"), "+0.050");
        assert_eq!(
            one("{{ seed0.bc | kn }} {{ seed0.best.label }} {{ seed0.last.index }}"),
            "10/200 DAgger 2 3"
        );
        assert_eq!(
            one("{{ bands.bc_rate.min }}–{{ bands.bc_rate.max }} {{ bands.peak.max }}"),
            "0.05–0.06 2"
        );
        assert_eq!(one("{{ all_significant }}"), "true");
    }

    #[test]
    fn filters_format_numbers() {
        assert_eq!(one("{{ 0.05 | pct }}"), "5.0%");
        assert_eq!(one("{{ 0.0644 | num }}"), "0.064");
        assert_eq!(one("{{ 0.064 | signed }} {{ -0.01 | signed(digits=2) }}"), "+0.064 -0.01");
        assert_eq!(one("{{ [0.027, 0.09] | ci }}"), "[0.027, 0.090]");
        assert_eq!(one("{{ [0.027, 0.09] | ci_pct }}"), "[2.7%, 9.0%]");
        assert_eq!(one("{{ [0.064, 0.188] | signed_ci }}"), "[+0.064, +0.188]");
        assert_eq!(one("{{ 2.345 | minutes }}"), "2.3 min");
        assert_eq!(fixed(-0.0001, 3), "0.000");
        assert_eq!(signed(-0.0001, 3), "+0.000");
    }

    #[test]
    fn claims_render_when_true_and_fail_naming_the_text_when_false() {
        assert_eq!(
            one("{{ claim(text=\"the gain is **real**\", holds=bands.diff.min > 0) }}"),
            "the gain is **real**"
        );
        let (out, problems) =
            render("Fine.\n\n{{ claim(text=\"BC beats DAgger\", holds=seed0.bc.rate > seed0.best.rate) }}\n");
        assert!(out.is_none());
        assert_eq!(problems.len(), 1);
        assert_eq!(problems[0].line, 3);
        assert_eq!(problems[0].problem, Problem::FalseClaim { text: "BC beats DAgger".into() });
    }

    #[test]
    fn missing_seeds_and_fields_are_missing_measurements_at_their_line() {
        let (_, problems) = render("a {{ seed0.bc.rate }}\n\nb {{ seed7.bc.rate | pct }}\n\nc {{ seed0.bc.nope }}\n\nd {{ seed0.bc.diff | signed }}\n");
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
        let src = "{% for s in seeds %}{{ s.seed }}:{{ s.bc | kn }} {% endfor %}\n";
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
    fn quantities_name_their_bindings() {
        let data = data();
        let paths: Vec<&str> = data.quantities.iter().map(|q| q.path.as_str()).collect();
        assert!(paths.contains(&"seed0.bc.rate"), "{paths:?}");
        assert!(paths.contains(&"seed0.best_val.wilson"), "{paths:?}");
        assert!(paths.contains(&"seed0.rounds[1].rate"), "{paths:?}");
        assert!(paths.contains(&"seed1.bonferroni_z"), "{paths:?}");
    }
}
