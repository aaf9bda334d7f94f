//! Exercise 1, predict then run: does DAgger leave BC unchanged, recover it, or make it
//! worse?
//!
//! 1. Decide before running anything. Write your choice into `PREDICTION` below:
//!    `Some("unchanged")`, `Some("recovers")` or `Some("worse")`.
//! 2. Run the check (it trains the chapter's loop once, seed 0; a release build takes
//!    minutes, and exercise 2 reuses the same run):
//!
//!    cargo test --release -p dagger --test ex1_predict -- --ignored --nocapture
//!
//! The check refuses to grade without a prediction. It then asserts that the loop behaves
//! as the chapter says (BC at most `bc_rate_max`, from meta.yaml's
//! `exercise_checks.ex1_predict`, and the validation-selected round above BC), and grades
//! your prediction against the 95% interval of that round's gain: what the loop measured,
//! not what it looks like. On seed 0 read that interval closely.

mod common;

/// Your prediction: `Some("unchanged")`, `Some("recovers")` or `Some("worse")`.
const PREDICTION: Option<&str> = None;

/// The three possible answers.
const CHOICES: [&str; 3] = ["unchanged", "recovers", "worse"];

/// What the loop did to BC, judged on the validation-selected round's gain over BC: a
/// recovery when its 95% interval lies above 0, worse when it lies below, else unchanged.
fn verdict(metrics: &common::Metrics) -> &'static str {
    let selected = &metrics.rounds[metrics.best_on_val];
    match selected.diff_ci {
        Some([lo, _]) if lo > 0.0 => "recovers",
        Some([_, hi]) if hi < 0.0 => "worse",
        _ => "unchanged",
    }
}

/// The committed prediction, or why there is nothing to grade yet.
fn committed(prediction: Option<&str>) -> Result<&str, String> {
    match prediction {
        None => Err(
            "no prediction yet: set PREDICTION in exercises/ex1_predict.rs to \
                     Some(\"unchanged\"), Some(\"recovers\") or Some(\"worse\"), then run the \
                     check again. It does not grade a guess made after seeing the answer."
                .to_string(),
        ),
        Some(p) if !CHOICES.contains(&p) => {
            Err(format!("PREDICTION is `{p}`; choose one of {CHOICES:?}"))
        }
        Some(p) => Ok(p),
    }
}

/// Compare a committed prediction with the measured verdict.
fn grade(prediction: &str, measured: &str) -> Result<String, String> {
    if prediction == measured {
        Ok(format!(
            "your prediction `{prediction}` matches what the loop measured"
        ))
    } else {
        Err(format!(
            "you predicted `{prediction}`; the loop measured `{measured}`. Read the interval of \
             the difference above, then the chapter's section on covariate shift"
        ))
    }
}

#[test]
fn refuses_to_grade_without_a_prediction() {
    let refusal = committed(None).unwrap_err();
    assert!(refusal.contains("set PREDICTION"), "{refusal}");
    let unknown = committed(Some("better")).unwrap_err();
    assert!(unknown.contains("choose one of"), "{unknown}");
    assert_eq!(committed(Some("worse")), Ok("worse"));
    assert!(grade("recovers", "recovers").is_ok());
    assert!(grade("unchanged", "recovers")
        .unwrap_err()
        .contains("measured `recovers`"));
}

#[test]
fn the_committed_prediction_is_blank_or_a_choice() {
    if PREDICTION.is_some() {
        committed(PREDICTION).unwrap();
    }
}

#[test]
fn thresholds_are_readable_from_meta_yaml() {
    let bc_max = common::threshold("ex1_predict", "bc_rate_max").unwrap();
    assert!(
        (0.0..=1.0).contains(&bc_max),
        "bc_rate_max = {bc_max} is not a rate"
    );
    let err = common::threshold("ex1_predict", "no_such_key").unwrap_err();
    assert!(err.contains("not set"), "{err}");
}

#[test]
fn the_verdict_follows_the_interval_of_the_difference() {
    let mut m = common::Metrics {
        rounds: common::rounds_of(&[10, 60]),
        best_on_test: 1,
        best_on_val: 1,
    };
    m.rounds[1].diff_ci = Some([0.18, 0.32]);
    assert_eq!(verdict(&m), "recovers");
    m.rounds[1].diff_ci = Some([-0.02, 0.08]);
    assert_eq!(verdict(&m), "unchanged");
    m.rounds[1].diff_ci = Some([-0.12, -0.01]);
    assert_eq!(verdict(&m), "worse");
}

/// The exercise itself (slow: trains the chapter's loop once; see the module docs).
#[test]
#[ignore = "trains the chapter's loop: cargo test --release -p dagger --test ex1_predict -- --ignored"]
fn ex1_predict() {
    // Refuse before spending minutes on a run.
    let prediction = committed(PREDICTION).unwrap_or_else(|refusal| panic!("{refusal}"));
    let bc_max = common::threshold("ex1_predict", "bc_rate_max").unwrap();
    let m = common::chapter_run().unwrap_or_else(|e| panic!("{e}"));
    let (bc, best) = (&m.rounds[0], &m.rounds[m.best_on_val]);
    let [lo, hi] = best.diff_ci.unwrap_or_default();
    println!("seed 0, test split:\n{}", common::curve(&m.rounds));
    println!(
        "selected on validation: {}; gain over BC {:+.1} points, 95% CI [{:+.1}, {:+.1}]",
        best.label,
        100.0 * best.diff.unwrap_or_default(),
        100.0 * lo,
        100.0 * hi
    );
    assert!(
        bc.rate <= bc_max,
        "BC reached {} on seed 0, above bc_rate_max = {}: BC is not failing from far starts as \
         the chapter says. Did the configuration change? Compare with meta.yaml's provenance.",
        common::pct(bc.rate),
        common::pct(bc_max)
    );
    assert!(
        best.rate > bc.rate,
        "the selected round, {}, reached {}, no better than BC's {}: the chapter says it beats BC",
        best.label,
        common::pct(best.rate),
        common::pct(bc.rate)
    );
    match grade(prediction, verdict(&m)) {
        Ok(message) => println!("{message}"),
        Err(message) => panic!("{message}"),
    }
}
