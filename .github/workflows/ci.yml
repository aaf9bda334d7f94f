name: ci

# One CI definition: .ci/run (formatting, clippy, the tests, the drift gate and the browser
# test), the same script that runs locally.

on:
  push:
  pull_request:

env:
  CARGO_TERM_COLOR: always

jobs:
  test:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
        with:
          fetch-depth: 0 # the gate checks that every record's commit is in the history
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - uses: Swatinem/rust-cache@v2
      - uses: actions/setup-node@v4
        with:
          node-version: 20
      - name: .ci/run
        run: sudo -E env "PATH=$PATH" bash .ci/run
