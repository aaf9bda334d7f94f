# Chapter 4.2, written by hand. The tool reads it; it never writes it.
id: ch4.2-corrections
title: "Corrections: Human-in-the-Loop Data"
subtitle: "When copying the expert is not enough: DAgger on PushT"
course: Robot Learning from the Ground Up
phase: "Phase 4: Learning from people"
artifact: dagger.rs
default_seed: 0
objectives:
  - Explain covariate shift, and why behaviour cloning trained on a narrow set of demonstrations fails on the full task however well it fits them.
  - Implement DAgger's loop (roll out, relabel with the expert, aggregate, retrain) and say what it needs from the expert.
  - Read a success rate with its Wilson interval, and decide whether a recovery is real from the interval of a difference.
  - Select a round without a winner's curse, using a validation split that the reported number never saw.
# Thresholds the practice checks assert (exercises/*.rs); the page shows them with each exercise.
exercise_checks:
  # PROVISIONAL, not yet set from a measurement.
  ex1_predict:
    bc_rate_max: 0.15
    best_rate_min: 0.25
  ex2_investigate:
    peak_beats_last_min: 0.0
