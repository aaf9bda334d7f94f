# Regenerate measured records and wall-clock ledger rows on a matrix of machines, and
# propose them as a pull request. Started by hand (Actions → measure → Run workflow).
#
# 1. `matrix` lists the shards from the tree: one (chapter, seed, tier) each
#    (`cargo xtask measure --list-matrix`), each with the runner label of its tier.
# 2. `shard` measures one shard per job on its tier's runner, in release
#    (`cargo xtask measure ID --seeds N --tier T --records-out DIR`), and uploads DIR.
# 3. `merge` downloads every shard, merges them into the tree (`cargo xtask measure
#    --merge ...`: nothing is written unless they all agree), runs each measured chapter's
#    experiments on its own runner (`cargo xtask measure ID --experiments`: they write no
#    ledger row), renders, runs the gate and opens a pull request with the records, the
#    ledger rows and the locks.
#
# Tier → runner label (RUNNERS below; edit it to match the runners the repository has).
# A tier named <arch>-<N>core is only accepted from a machine with that architecture and
# N logical cores, so a label that gives other hardware fails its shard at once:
#   x86_64-2core  ubuntu-latest          (the standard runner of a private repository)
#   x86_64-4core  ubuntu-latest          (the standard runner of a public repository)
#   x86_64-8core  ubuntu-latest-8-cores  (a larger runner; the label is the one the
#                                         organisation gave it)
#   aarch64-4core ubuntu-24.04-arm       (the arm64 runner of a public repository)
name: measure

on:
  workflow_dispatch:
    inputs:
      chapters:
        description: "Chapter ids, comma-separated (empty: every measured chapter)"
        required: false
        default: ""
      seeds:
        description: "Seeds, comma-separated (empty: each chapter's committed seeds, else 0,1,2)"
        required: false
        default: ""
      tiers:
        description: "Tiers, comma-separated (empty: the tiers of each chapter's ledger rows)"
        required: false
        default: ""

env:
  CARGO_TERM_COLOR: always
  RUNNERS: x86_64-2core=ubuntu-latest,x86_64-4core=ubuntu-latest,x86_64-8core=ubuntu-latest-8-cores,aarch64-4core=ubuntu-24.04-arm

permissions:
  contents: read

jobs:
  matrix:
    runs-on: ubuntu-latest
    outputs:
      matrix: ${{ steps.list.outputs.matrix }}
    steps:
      - uses: actions/checkout@v4.2.2
      - name: Toolchain
        run: rustup toolchain install stable --profile minimal && rustup default stable
      - name: List the shards
        id: list
        env:
          CHAPTERS: ${{ inputs.chapters }}
          SEEDS: ${{ inputs.seeds }}
          TIERS: ${{ inputs.tiers }}
        run: |
          matrix=$(cargo xtask measure --list-matrix --chapters "$CHAPTERS" --seeds "$SEEDS" --tiers "$TIERS" --runners "$RUNNERS")
          echo "$matrix"
          echo "matrix=$matrix" >> "$GITHUB_OUTPUT"

  shard:
    needs: matrix
    name: ${{ matrix.chapter }} seed ${{ matrix.seed }} on ${{ matrix.tier }}
    runs-on: ${{ matrix.runner }}
    strategy:
      fail-fast: false
      matrix: ${{ fromJSON(needs.matrix.outputs.matrix) }}
    steps:
      - uses: actions/checkout@v4.2.2
      - name: Toolchain
        run: rustup toolchain install stable --profile minimal && rustup default stable
      - name: Measure
        env:
          CHAPTER: ${{ matrix.chapter }}
          SEED: ${{ matrix.seed }}
          TIER: ${{ matrix.tier }}
          SHARD: ${{ runner.temp }}/shard
        run: cargo xtask measure "$CHAPTER" --seeds "$SEED" --tier "$TIER" --records-out "$SHARD"
      - uses: actions/upload-artifact@v4.6.2
        with:
          name: shard-${{ matrix.chapter }}-${{ matrix.tier }}-seed${{ matrix.seed }}
          path: ${{ runner.temp }}/shard
          if-no-files-found: error
          retention-days: 7

  merge:
    needs: [matrix, shard]
    runs-on: ubuntu-latest
    permissions:
      contents: write
      pull-requests: write
    steps:
      - uses: actions/checkout@v4.2.2
      - name: Toolchain
        run: rustup toolchain install stable --profile minimal && rustup default stable
      # Each artifact into its own directory: shards/shard-<chapter>-<tier>-seed<N>/.
      - uses: actions/download-artifact@v4.3.0
        with:
          pattern: shard-*
          path: ${{ runner.temp }}/shards
      - name: Merge, render and check
        env:
          SEEDS: ${{ inputs.seeds }}
          SHARDS: ${{ runner.temp }}/shards
          MATRIX: ${{ needs.matrix.outputs.matrix }}
        run: |
          cargo xtask measure --merge "$SHARDS"/* --seeds "$SEEDS"
          for id in $(echo "$MATRIX" | grep -o '"chapter":"[^"]*"' | cut -d'"' -f4 | sort -u); do
            cargo xtask measure "$id" --experiments
          done
          cargo xtask render-chapter
          cargo xtask check
      - uses: peter-evans/create-pull-request@v7.0.8
        with:
          branch: measure/run-${{ github.run_id }}
          commit-message: "Re-measure on the matrix: records, wall-clock ledger rows and locks"
          title: "Re-measure on the matrix (run ${{ github.run_id }})"
          body: |
            Records, ledger rows and locks from the `measure` workflow, run ${{ github.run_id }}
            (chapters `${{ inputs.chapters }}`, seeds `${{ inputs.seeds }}`, tiers `${{ inputs.tiers }}`;
            empty means each chapter's default). The shards agreed on commit, code and
            configuration; the gate is clean.
          add-paths: |
            chapter/**/measured/*.json
            chapter/**/measured/*/*.json
            chapter/wallclock.csv
            chapter/**/chapter.lock
