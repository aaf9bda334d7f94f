//! Exercise 2, investigation: which round peaks, is the curve monotonic, and does the peak
//! move across seeds?
//!
//! Write your three answers down first. Then run the check; it reads seed 0's curve from
//! the chapter's run (the same one exercise 1 made: it trains only if that run is not there
//! yet) and the other seeds from the chapter's measured records:
//!
//!    cargo test --release -p dagger --test ex2_investigate -- --ignored --nocapture
//!
//! It prints every seed's curve, peak and whether it is monotonic, and asserts that on some
//! seed (seed 0 from this run, or a measured record) a round does worse than an earlier one
//! by at least `worse_than_earlier_min` (meta.yaml, `extra.exercise_checks.ex2_investigate`):
//! more rounds are not automatically better, even where they usually help.

mod common;

#[test]
fn thresholds_are_readable_from_meta_yaml() {
    let min = common::threshold("ex2_investigate", "worse_than_earlier_min").unwrap();
    assert!(
        (0.0..1.0).contains(&min),
        "worse_than_earlier_min = {min} is not a rate difference"
    );
}

#[test]
fn the_peak_is_the_earliest_highest_round() {
    let rounds = common::rounds_of(&[10, 35, 62, 62, 58]);
    assert_eq!(common::peak(&rounds), 2);
    assert!(!common::monotonic(&rounds));
    let rising = common::rounds_of(&[10, 35, 35, 70]);
    assert_eq!(common::peak(&rising), 3);
    assert!(common::monotonic(&rising));
}

#[test]
fn a_run_is_made_once_and_then_reused() {
    // The smallest real run: the same code path as the chapter's run, in seconds.
    let args = ["--smoke", "--seed", "7"];
    let first = common::run_cached(&args).unwrap();
    let written = std::fs::metadata(first.join("metrics.json"))
        .unwrap()
        .modified()
        .unwrap();
    let second = common::run_cached(&args).unwrap();
    assert_eq!(first, second);
    let again = std::fs::metadata(second.join("metrics.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(
        written, again,
        "the second call must reuse the first run, not train again"
    );
    let m = common::metrics(&second).unwrap();
    assert_eq!(m.rounds[0].label, "BC");
    // Other arguments are another run.
    assert_ne!(
        common::run_cached(&["--smoke", "--seed", "8"]).unwrap(),
        first
    );
}

/// The exercise itself (slow unless exercise 1 already made the run; see the module docs).
#[test]
#[ignore = "needs the chapter's run: cargo test --release -p dagger --test ex2_investigate -- --ignored"]
fn ex2_investigate() {
    let min = common::threshold("ex2_investigate", "worse_than_earlier_min").unwrap();
    let m = common::chapter_run().unwrap_or_else(|e| panic!("{e}"));
    let (peak, last) = (common::peak(&m.rounds), m.rounds.len() - 1);
    let (p, l) = (&m.rounds[peak], &m.rounds[last]);
    println!(
        "seed 0 (this run), test split:\n{}",
        common::curve(&m.rounds)
    );
    println!(
        "peak: {} at {}; last round: {} at {}; monotonic: {}",
        p.label,
        common::pct(p.rate),
        l.label,
        common::pct(l.rate),
        common::monotonic(&m.rounds)
    );
    let records = common::measured_records().unwrap_or_else(|e| panic!("{e}"));
    for r in &records {
        let rounds = &r.metrics.rounds;
        let at = common::peak(rounds);
        println!(
            "seed {} (measured record): peak {} at {}, monotonic: {}",
            r.seed,
            rounds[at].label,
            common::pct(rounds[at].rate),
            common::monotonic(rounds)
        );
    }
    if records.is_empty() {
        println!("no measured records yet: `cargo xtask measure` writes them for every seed");
    }
    // The largest fall from a round to any later one, on any seed.
    let mut curves = vec![(0, &m.rounds)];
    curves.extend(records.iter().map(|r| (r.seed, &r.metrics.rounds)));
    let mut fall = (0.0f64, 0, "", "");
    for (seed, rounds) in curves {
        for (i, earlier) in rounds.iter().enumerate() {
            for later in rounds.iter().skip(i + 1) {
                if earlier.rate - later.rate > fall.0 {
                    fall = (
                        earlier.rate - later.rate,
                        seed,
                        &earlier.label,
                        &later.label,
                    );
                }
            }
        }
    }
    let (drop, seed, from, to) = fall;
    println!(
        "largest fall: {:.1} points on seed {seed}, {from} to {to}",
        100.0 * drop
    );
    assert!(
        drop >= min,
        "on no seed does a round do worse than an earlier one by worse_than_earlier_min = {:.1} \
         points (the largest fall is {:.1} points, seed {seed}, {from} to {to})",
        100.0 * min,
        100.0 * drop
    );
}
