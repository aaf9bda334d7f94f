# The course's doctrine, checked by `cargo xtask check` on every chapter (see the README's
# "Course rules"). Written by hand; the tool reads it and never writes it.
rules:
  # Every artifact is one file a learner reads line by line: at most 450 lines, and a
  # warning above 400.
  line_cap:
    hard: 450
    soft: 400
  # Framework layers that would hide the lesson. A chapter that needs one says so in its
  # meta.yaml, e.g. `allow_imports: [transformers]`.
  forbidden_imports:
    - hydra
    - omegaconf
    - pytorch_lightning
    - stable_baselines3
    - gym
    - gymnasium
    - transformers
  # No draft banners, placeholder tags or contradictory "intentionally omitted" comments
  # on a page.
  draft_residue: true
