//! The statistics a chapter reports its success rates with: Wilson intervals for one rate,
//! Newcombe intervals for a difference of two, a Bonferroni z for several comparisons, and
//! the exact McNemar test for two policies graded on the same starts.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

/// z for a two-sided 95% interval.
pub const Z95: f64 = 1.959963985;

/// Wilson score interval for k successes out of n. Unlike the normal approximation it
/// stays inside [0, 1] and behaves at k = 0, which a weak policy often hits.
pub fn wilson(k: usize, n: usize, z: f64) -> [f64; 2] {
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// Newcombe's hybrid score interval for p_a - p_b, built from the two Wilson intervals. It
/// treats the two samples as independent, which is conservative for two policies graded on
/// the same starts when their outcomes go together; it excludes 0 when the difference is
/// significant.
pub fn newcombe(ka: usize, na: usize, kb: usize, nb: usize, z: f64) -> [f64; 2] {
    let (pa, pb) = (ka as f64 / na as f64, kb as f64 / nb as f64);
    let ([la, ua], [lb, ub]) = (wilson(ka, na, z), wilson(kb, nb, z));
    let d = pa - pb;
    let lo = d - ((pa - la).powi(2) + (ub - pb).powi(2)).sqrt();
    let hi = d + ((ua - pa).powi(2) + (pb - lb).powi(2)).sqrt();
    [lo, hi]
}

/// z for m simultaneous two-sided 95% intervals (Bonferroni): comparing m policies with one
/// baseline is m tests, and picking the best of them is only fair at this stricter level.
pub fn bonferroni_z(m: usize) -> f64 {
    let normal = Normal::new(0.0, 1.0).expect("standard normal");
    normal.inverse_cdf(1.0 - 0.05 / (2.0 * m as f64))
}

/// Exact two-sided McNemar test: of the `wins + losses` starts on which two policies
/// disagree, policy A solved `wins`; under "neither is better" each disagreement goes
/// either way with probability 1/2. Returns the probability of a split at least this
/// uneven (binomial, both tails), 1 when they never disagree.
pub fn mcnemar_exact(wins: usize, losses: usize) -> f64 {
    let (n, low) = (wins + losses, wins.min(losses));
    let mut term = 0.5f64.powi(n as i32); // P(X = 0) for X ~ Binomial(n, 1/2)
    let mut tail = 0.0;
    for i in 0..=low {
        tail += term;
        term *= (n - i) as f64 / (i + 1) as f64;
    }
    (2.0 * tail).min(1.0)
}

/// Policy A against policy B on the same starts (`a[i]` and `b[i]` are the outcomes from
/// start i): the difference of their rates with its 95% Newcombe interval, and the paired
/// view of it, the starts only one of them solves with McNemar's exact p-value.
#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Gain {
    /// p_a - p_b.
    pub diff: f64,
    pub diff_ci: [f64; 2],
    /// Whether A is better at the 95% level: `diff_ci` lies above 0 (B is better when it
    /// lies below).
    pub significant: bool,
    /// Starts A solves and B does not.
    pub wins: usize,
    /// Starts B solves and A does not.
    pub losses: usize,
    pub mcnemar_p: f64,
}

/// `+0.215, 95% CI [+0.147, +0.283] excludes 0; paired: 48 vs 5, McNemar p < 0.001`.
impl std::fmt::Display for Gain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ([lo, hi], d) = (self.diff_ci, self.diff);
        let sig = if lo > 0.0 || hi < 0.0 { "excludes" } else { "includes" };
        let (w, l) = (self.wins, self.losses);
        let p = if self.mcnemar_p < 0.001 {
            "< 0.001".into()
        } else {
            format!("= {:.3}", self.mcnemar_p)
        };
        write!(f, "{d:+.3}, 95% CI [{lo:+.3}, {hi:+.3}] {sig} 0; paired: {w} vs {l}, McNemar p {p}")
    }
}

/// Compares outcomes `a` with outcomes `b`, start by start.
pub fn gain(a: &[bool], b: &[bool]) -> Gain {
    assert_eq!(a.len(), b.len(), "a paired comparison needs the same starts");
    let (n, ka, kb) = (a.len(), successes(a), successes(b));
    let diff_ci = newcombe(ka, n, kb, n, Z95);
    let wins = a.iter().zip(b).filter(|(x, y)| **x && !**y).count();
    let losses = a.iter().zip(b).filter(|(x, y)| !**x && **y).count();
    Gain {
        diff: ka as f64 / n as f64 - kb as f64 / n as f64,
        diff_ci,
        significant: diff_ci[0] > 0.0,
        wins,
        losses,
        mcnemar_p: mcnemar_exact(wins, losses),
    }
}

/// A policy's outcomes on the held-out splits, one per start, in start order; `far` is the
/// test starts beyond the demos' radius.
pub struct Splits {
    pub test: Vec<bool>,
    pub far: Vec<bool>,
    pub val: Vec<bool>,
    pub dev: Vec<bool>,
}

/// One row of a results table: a policy's successes on each split, its test rate with a
/// Wilson interval, and its gain over a baseline on the same test starts (the baseline's
/// own row compares it with itself: no gain), also at a Bonferroni-adjusted level.
#[derive(Serialize, Clone, Debug)]
pub struct Row {
    pub label: String,
    pub k: usize,
    pub n: usize,
    pub rate: f64,
    pub wilson: [f64; 2],
    pub far_k: usize,
    pub far_n: usize,
    pub val_k: usize,
    pub val_n: usize,
    pub dev_k: usize,
    pub dev_n: usize,
    pub frames: usize,
    #[serde(flatten)]
    pub vs_bc: Gain,
    pub bonferroni_ci: [f64; 2],
    pub bonferroni_significant: bool,
    /// Each split's outcomes as [`bits`].
    pub test_outcomes: String,
    pub val_outcomes: String,
    pub dev_outcomes: String,
    #[serde(skip)]
    pub test: Vec<bool>,
}

/// The header of [`Row`]'s `Display`, column for column.
pub fn header() -> String {
    let names = ("round", "test k/n", "rate", "95% Wilson CI", "val k/n", "dev k/n", "frames");
    let (a, b, c, d, e, g, h) = names;
    format!("{a:<10} {b:>9} {c:>7}  {d:<14}  {e:>9}  {g:>9}  {h:>8}")
}

impl Row {
    /// `baseline` is the baseline's test outcomes (None: this row is the baseline), and
    /// `z_family` the z of the Bonferroni-adjusted interval.
    pub fn new(
        label: &str,
        frames: usize,
        s: Splits,
        baseline: Option<&[bool]>,
        z_family: f64,
    ) -> Row {
        let (k, n) = (successes(&s.test), s.test.len());
        let base = baseline.unwrap_or(&s.test);
        let bonferroni_ci = newcombe(k, n, successes(base), base.len(), z_family);
        Row {
            label: label.to_string(),
            k,
            n,
            rate: k as f64 / n as f64,
            wilson: wilson(k, n, Z95),
            far_k: successes(&s.far),
            far_n: s.far.len(),
            val_k: successes(&s.val),
            val_n: s.val.len(),
            dev_k: successes(&s.dev),
            dev_n: s.dev.len(),
            frames,
            vs_bc: gain(&s.test, base),
            bonferroni_ci,
            bonferroni_significant: bonferroni_ci[0] > 0.0,
            test_outcomes: bits(&s.test),
            val_outcomes: bits(&s.val),
            dev_outcomes: bits(&s.dev),
            test: s.test,
        }
    }
}

/// `DAgger 4      56/200   28.0%  [0.222, 0.346]     47/200     56/200     18947`.
impl std::fmt::Display for Row {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (label, [lo, hi], pct) = (&self.label, self.wilson, 100.0 * self.rate);
        let test = format!("{}/{}", self.k, self.n);
        let val = format!("{}/{}", self.val_k, self.val_n);
        // A split not graded in this run (an empty one) shows as a dash, not as 0/0.
        let dev = match self.dev_n {
            0 => "-".to_string(),
            n => format!("{}/{n}", self.dev_k),
        };
        let frames = self.frames;
        write!(f, "{label:<10} {test:>9} {pct:>6.1}%  [{lo:.3}, {hi:.3}]  {val:>9}  {dev:>9}  {frames:>8}")
    }
}

/// A control: its row, and the chosen policy's gain over it on the same test starts.
#[derive(Serialize, Clone, Debug)]
pub struct Control {
    #[serde(flatten)]
    pub row: Row,
    pub selected_gain: Gain,
}

/// One policy's data trained on several times, with other initialisation and shuffle
/// seeds: the test successes `k` of each training run out of `n`, the first run first.
#[derive(Serialize, Clone, Debug)]
pub struct Retrained {
    pub label: String,
    pub k: Vec<usize>,
    pub n: usize,
}

/// One number from parts that each keep to digits of their own, most significant first:
/// `(name, value, radix)` puts `value` below `radix`, so no part can carry into the next,
/// where two different parts would give the same number without anyone noticing.
pub fn digits(parts: &[(&str, u64, u64)]) -> u64 {
    let mut id: u64 = 0;
    for &(name, value, radix) in parts {
        assert!(
            value < radix,
            "{name} {value} does not fit below {radix}: it would reach another's ids"
        );
        id = id
            .checked_mul(radix)
            .and_then(|x| x.checked_add(value))
            .expect("the parts fit in 64 bits");
    }
    id
}

/// How many of `outcomes` are successes.
pub fn successes(outcomes: &[bool]) -> usize {
    outcomes.iter().filter(|&&won| won).count()
}

/// Outcomes as a compact string, one `1` (success) or `0` per start, in start order.
pub fn bits(outcomes: &[bool]) -> String {
    outcomes.iter().map(|&won| if won { '1' } else { '0' }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_published_interval() {
        let [lo, hi] = wilson(10, 200, Z95);
        assert!((lo - 0.027_382_6).abs() < 1e-6 && (hi - 0.089_578_1).abs() < 1e-6);
        assert_eq!(wilson(0, 10, Z95)[0], 0.0);
    }

    #[test]
    fn newcombe_matches_the_courses_original_result() {
        let [lo, hi] = newcombe(35, 200, 10, 200, Z95);
        assert_eq!((format!("{lo:.3}"), format!("{hi:.3}")), ("0.064".into(), "0.188".into()));
    }

    #[test]
    fn bonferroni_z_for_one_comparison_is_the_plain_one() {
        assert!((bonferroni_z(1) - Z95).abs() < 1e-6);
        assert!((bonferroni_z(4) - 2.497_705_474_412_373_7).abs() < 1e-9);
    }

    #[test]
    fn mcnemar_matches_the_binomial_by_hand() {
        // 0 vs 5 disagreements: 2 * (1/2)^5.
        assert!((mcnemar_exact(0, 5) - 0.0625).abs() < 1e-15);
        assert!((mcnemar_exact(5, 0) - 0.0625).abs() < 1e-15);
        // 2 vs 8: 2 * (1 + 10 + 45) / 1024.
        assert!((mcnemar_exact(2, 8) - 112.0 / 1024.0).abs() < 1e-15);
        // An even split, and no disagreement at all, are no evidence.
        assert_eq!(mcnemar_exact(4, 4), 1.0);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // Large counts stay finite and small.
        let p = mcnemar_exact(10, 150);
        assert!(p > 0.0 && p < 1e-25, "{p}");
    }

    #[test]
    fn gain_counts_the_starts_only_one_policy_solves() {
        let a = [true, true, false, true, false];
        let b = [true, false, false, false, true];
        let g = gain(&a, &b);
        assert_eq!((g.wins, g.losses), (2, 1));
        assert!((g.diff - 0.2).abs() < 1e-12);
        assert_eq!(g.diff_ci, newcombe(3, 5, 2, 5, Z95));
        assert!(!g.significant);
        assert_eq!(g.mcnemar_p, 1.0);
        assert_eq!(bits(&a), "11010");
        assert_eq!(
            g.to_string(),
            "+0.200, 95% CI [-0.322, +0.599] includes 0; paired: 2 vs 1, McNemar p = 1.000"
        );
    }

    #[test]
    fn digits_keep_each_part_apart_and_refuse_an_overflow() {
        let parts =
            |s, r, e| digits(&[("seed", s, 1_000_000), ("round", r, 100), ("episode", e, 10_000)]);
        assert_eq!(parts(2, 3, 17), 2 * 1_000_000 + 3 * 10_000 + 17);
        assert_ne!(parts(0, 1, 0), parts(0, 0, 9_999));
        let overflow = std::panic::catch_unwind(|| parts(0, 0, 10_000)).unwrap_err();
        let message = overflow.downcast_ref::<String>().unwrap();
        assert!(message.contains("episode 10000 does not fit below 10000"), "{message}");
    }

    #[test]
    fn a_row_grades_against_its_baseline() {
        let splits = |t: &[bool]| Splits {
            test: t.to_vec(),
            far: t[..2].to_vec(),
            val: vec![true],
            dev: vec![],
        };
        let bc = Row::new("BC", 10, splits(&[false, false, true, false]), None, Z95);
        assert_eq!((bc.k, bc.vs_bc.diff, bc.vs_bc.mcnemar_p, bc.far_n), (1, 0.0, 1.0, 2));
        let r = Row::new("DAgger 1", 20, splits(&[true, true, false, true]), Some(&bc.test), 2.5);
        assert_eq!(
            (r.k, r.vs_bc.wins, r.vs_bc.losses, r.test_outcomes.as_str()),
            (3, 3, 1, "1101")
        );
        assert_eq!(r.bonferroni_ci, newcombe(3, 4, 1, 4, 2.5));
        assert_eq!(format!("{r}").len(), header().len());
    }

    #[test]
    fn a_gain_below_zero_excludes_zero_too() {
        let (a, b) = (vec![false; 40], vec![true; 40]);
        let g = gain(&a, &b);
        assert!(!g.significant && g.diff_ci[1] < 0.0);
        assert!(g.to_string().contains("excludes 0"), "{g}");
    }

    #[test]
    #[should_panic(expected = "the same starts")]
    fn gain_refuses_outcomes_of_different_lengths() {
        gain(&[true], &[true, false]);
    }
}
