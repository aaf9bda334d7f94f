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
# Keys of the chapter's own (its templates and exercise checks read them as `extra.KEY`).
extra:
# Thresholds the practice checks assert (exercises/*.rs); the page shows them with each exercise.
# Provenance: the measured records measured/seed0..2.json (cargo xtask measure at commit
# 3bab8a2, 2026-12-12, 2-core x86_64; re-measured 2026-12-15 for commit fbe18fc, every metric
# unchanged), and the checks' own run of seed 0 (release build), which reproduced seed 0's
# table (last rerun 2026-12-15, on commit d8518ae: both checks pass).
# Seed 0, which the checks run: BC 5/200; the validation-selected round, DAgger 2, 14/200
# (gain 95% CI [+0.2, +9.1] points, so exercise 1's measured answer is "recovers"); its peak
# 1.0 point above the last round. Across the three seeds: BC 5 to 9 of 200, selected round
# 14 to 25 of 200, peak 1.0 to 4.5 points above the last round. bc_rate_max leaves 2.5 points
# (5 episodes of 200) for another machine's floating point; peak_beats_last_min asks for one
# episode of 200, half of seed 0's margin. Rerun
# `cargo test --release -p dagger --test ex1_predict --test ex2_investigate -- --ignored`
# and revise these whenever the records are measured again.
  exercise_checks:
    ex1_predict:
      bc_rate_max: 0.05
    ex2_investigate:
      peak_beats_last_min: 0.005
