# The practice exercises as the chapter page shows them (`cargo xtask render-chapter`).
# Each `id` names its check, `exercises/<id>.rs`, a cargo test of the `dagger` crate; the
# thresholds a check asserts live under `exercise_checks` in meta.yaml. No measured number is
# written here: the page fills the data part of each answer from `measured/seed<N>.json`.

- id: ex1_predict
  title: "Predict, then run: what does DAgger do to BC?"
  objective: >-
    Tell a real recovery from noise: read two success rates with their Wilson intervals,
    and the interval of their difference.
  predict: >-
    Train behaviour cloning on demos that all start near the goal, then run four DAgger
    rounds (seed 0, the chapter's configuration). Tested from the full start annulus, does
    DAgger leave BC unchanged, recover it, or make it worse?
  choices: [unchanged, recovers, worse]
  record: >-
    Set `PREDICTION` at the top of `exercises/ex1_predict.rs` to `Some("unchanged")`,
    `Some("recovers")` or `Some("worse")`. The check refuses to grade while it is `None`.
  command: cargo test --release -p dagger --test ex1_predict -- --ignored
  data: recovery
  answer: |
    BC fits its demos well, but every demo starts close to the goal. From a far start the
    policy meets states it has never seen, drifts, and does not come back: that is
    covariate shift, and more epochs do not fix it. DAgger's rollouts visit exactly those
    states, and the expert's labels there are exactly what the aggregate data set lacked.
    Whether those labels beat as many frames of expert demonstrations from the whole start
    range is another question, which the chapter's controls answer.

    "Significant" here means the 95% interval of the *difference* (Newcombe's, built from
    the two Wilson intervals) excludes 0. Two overlapping Wilson intervals do not by
    themselves mean "no difference", and two rates that differ do not by themselves mean a
    recovery.
- id: ex2_investigate
  title: "Investigate: which round peaks?"
  objective: >-
    Read a learning curve across rounds and seeds without over-reading it: find the peak,
    check whether the curve is monotonic, and see whether the peak is the same round on
    every seed.
  predict: >-
    More rounds mean more expert labels. Which round do you expect to do best on the test
    split, is the curve monotonic (every round at least as good as the one before), and is
    the peak the same round on every seed?
  record: >-
    Write your three answers down before running anything (or record them here), then run
    the check. It reads seed 0's curve from the same run as exercise 1 (it does not train
    twice) and the other seeds from the chapter's measured records.
  command: cargo test --release -p dagger --test ex2_investigate -- --ignored
  data: peaks
  answer: |
    Each round retrains from scratch on everything collected so far, and each round's
    rollouts come from the policy of the round before, with less and less help from the
    expert (beta decays). Usually the labels help, and the curve climbs. But nothing makes
    it rise every round: a round can add labels
    from states that pull the fit away from what mattered, and with 200 test episodes a
    round's interval is several points wide, so neighbouring rounds often cannot be told
    apart at all. That is why the chapter selects the round on a validation split instead of
    taking the last one, or the best one on test.
