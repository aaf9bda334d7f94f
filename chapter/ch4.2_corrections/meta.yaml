# Chapter 4.2, written by hand. The tool reads it; it never writes it.
id: ch4.2-corrections
title: "Corrections: Human-in-the-Loop Data"
subtitle: "When copying the expert is not enough: DAgger on PushT"
course: Robot Learning from the Ground Up
phase: "Phase 4: Learning from people"
artifact: dagger.rs
default_seed: 0
# The artifact's policies (BC's and the validation-selected round's) for the default seed,
# kept by `cargo xtask measure` in measured/: the page's live demo runs them.
keep: [bc.safetensors, policy.safetensors]
objectives:
  - Explain covariate shift, and why behaviour cloning trained on a narrow set of demonstrations fails on the full task however well it fits them.
  - Implement DAgger's loop (roll out, relabel with the expert, aggregate, retrain) and say what it needs from the expert.
  - Read a success rate with its Wilson interval, and decide whether a recovery is real from the interval of a difference.
  - Select a round without a winner's curse, using a validation split that the reported number never saw.
# The reactive clone's ceiling for this expert, which "The honest ceiling" quotes: BC, the
# same policy and training, on N demos from the whole start annulus (r_max 0.24, its outer
# radius), so that coverage is not what it lacks. The artifact needs a DAgger round, so each
# runs one of a single rollout; the page reads only the BC row (rounds[0]). Measure with
# `cargo xtask measure ch4.2-corrections --experiment NAME`.
experiments:
  ceiling50:
    args: ["--bc-demos", "50", "--r-max", "0.24", "--dagger-iters", "1", "--rollouts", "1"]
    seeds: [0]
  ceiling200:
    args: ["--bc-demos", "200", "--r-max", "0.24", "--dagger-iters", "1", "--rollouts", "1"]
    seeds: [0]
  ceiling400:
    args: ["--bc-demos", "400", "--r-max", "0.24", "--dagger-iters", "1", "--rollouts", "1"]
    seeds: [0]
  # What DAgger adds, against its strongest controls ("What DAgger adds" reads it): the
  # chapter's own run (the same rounds and selection as measured/seed<N>.json, bit for bit),
  # then BC on BC's demos topped up with expert demos to the selected round's frame count,
  # from DAgger's full-range starts and from the near starts, each graded on the same test
  # starts; and BC, the selected round and both controls retrained with 3 more
  # initialisation and shuffle seeds on the same data (training noise).
  controls:
    args: ["--controls", "--retrains", "3"]
    seeds: [0, 1, 2]
# Numbers the page shows as written, on purpose: the confidence level, and the practice
# checks' thresholds below.
literals: ["95%", "0.05", "0.005"]
# Keys of the chapter's own (its templates and exercise checks read them as `extra.KEY`).
extra:
# Thresholds the practice checks assert (exercises/*.rs); the page shows them with each exercise.
# Provenance: the measured records measured/seed0..2.json (cargo xtask measure at commit
# 62b9906, 2026-12-21, 2-core x86_64, on the fresh test split, its first and only
# evaluation). Seed 0, which the checks run: BC 6/200; the validation-selected round,
# DAgger 4, 60/200 (gain 95% CI [+20.2, +33.9] points, so exercise 1's measured answer is
# "recovers"). Seed 0's curve (6, 24, 44, 50, 60 of 200) never falls; seed 1's peaks at
# DAgger 2 (63) and ends at 59, seed 2's peaks at DAgger 3 (81) and ends at 67, the largest
# fall on the three seeds. bc_rate_max leaves 2 points above seed 0's BC (3.0%);
# worse_than_earlier_min asks for one episode of 200 on some seed.
# Rerun
# `cargo test --release -p dagger --test ex1_predict --test ex2_investigate -- --ignored`
# and revise these whenever the records are measured again.
  exercise_checks:
    ex1_predict:
      bc_rate_max: 0.05
    ex2_investigate:
      worse_than_earlier_min: 0.005
