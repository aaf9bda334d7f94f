#!/usr/bin/env bash
# Proof that a change moved no behaviour: render the real course and every fixture course,
# and run the gate (JSON) on every fixture tree, with the tool built at BASE and at the
# work tree; then compare the two sets of outputs byte for byte.
#
#   scripts/same-outputs.sh BASE        # e.g. scripts/same-outputs.sh origin/main
#
# The real course is a clone of HEAD (commit the chapter's changes first); the tool is the
# work tree's. Exits 0 when every site is the same bytes and every gate report the same list, 1 when
# anything differs (the differences are printed), 2 on a usage or build error. Works in
# target/same-outputs/ and leaves the tree as it was.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
if [ $# -ne 1 ]; then
    echo "usage: scripts/same-outputs.sh BASE" >&2
    exit 2
fi
base=$(git rev-parse --verify "$1^{commit}") || { echo "error: $1 is not a commit" >&2; exit 2; }
work="$PWD/target/same-outputs"
rm -rf "$work"
mkdir -p "$work"

# The tool at BASE, built in a worktree and a target directory of its own, and the tool as
# the work tree has it. (One target directory for both would not do: cargo names a
# workspace's artifacts by their path inside the workspace, so the second build can take
# the first one's binary for its own.) The base's target directory is kept between runs,
# so its dependencies are built once.
target="${CARGO_TARGET_DIR:-$PWD/target}"
base_target="$target/same-outputs-base"
git worktree add --quiet --detach "$work/base-src" "$base"
trap 'git worktree remove --force "$work/base-src" 2>/dev/null || true' EXIT
build() { # SRC TARGET OUT
    (cd "$1" && CARGO_TARGET_DIR="$2" cargo build --quiet --package chapterkit --bins </dev/null)
    mkdir -p "$3"
    cp "$2/debug/xtask" "$2/debug/check_prose_code_drift" "$3/"
}
build "$work/base-src" "$base_target" "$work/bin-base"
build "$PWD" "$target" "$work/bin-head"
if ! git diff --quiet "$base" -- src Cargo.toml Cargo.lock templates \
    && cmp -s "$work/bin-base/xtask" "$work/bin-head/xtask"; then
    echo "error: the tool at $base and the work tree's are the same binary, though their sources differ" >&2
    exit 2
fi

# One tree through one tool: the gate's JSON, then a render of every chapter. Both runs use
# the same paths, so any path the outputs print is the same.
run() { # WHICH NAME SOURCE-KIND SOURCE
    local which=$1 name=$2 kind=$3 src=$4
    local tree="$work/tree/$name" out="$work/out-$which/$name"
    rm -rf "$work/tree/$name"
    mkdir -p "$work/tree" "$out"
    case $kind in
        clone) git clone --quiet --no-local "$src" "$tree" ;;
        copy) cp -R "$src" "$tree" ;;
        page) cp -R tests/fixtures/page "$tree"
              cp -R chapter/ch4.2_corrections/templates "$tree/chapter/ch-page/templates"
              if [ -d chapter/ch4.2_corrections/assets ]; then
                  cp -R chapter/ch4.2_corrections/assets "$tree/chapter/ch-page/assets"
              fi ;;
        # Trees with problems, so the findings (not only a clean report) are compared: a
        # broken link, formula, directive and number in the site course; changed code, a
        # hand-typed number and a misused binding in the measured one.
        broken-site) cp -R tests/fixtures/site "$tree"
              printf '\n## More\n\nSee [nowhere](@/nope#x), [a file](missing.png), $\\farc{a}{b}$.\n\n```\n[include-by-region: count-intro.py#nope]\n```\n\n```\n[include-by-region: count-intro.py]\n```\n\n[include-by-region: count-intro.py#x]\n' \
                  >>"$tree/chapter/01-intro/prose/chapter.md"
              sed -i 's/^title: .*/&\nsubtitel: typo/' "$tree/chapter/02-loops/meta.yaml" ;;
        broken-measure) cp -R tests/fixtures/measure "$tree"
              sed -i '0,/let /s//let _drift = 1; let /' "$tree/chapter/ch-tiny/tiny.rs"
              printf '\nIt reached 27.3%% once, {{ claim(text="always", holds=1 == 1) }}.\n' \
                  >>"$tree/chapter/ch-tiny/prose/chapter.md" ;;
    esac
    local bin="$work/bin-$which"
    set +e
    "$bin/check_prose_code_drift" --root "$tree" --format json >"$out/gate.json" 2>"$out/gate.stderr" </dev/null
    echo "exit $?" >>"$out/gate.stderr"
    rm -rf "$work/site"
    "$bin/xtask" render-chapter --root "$tree" --out "$work/site" >"$out/render.stdout" 2>"$out/render.stderr" </dev/null
    echo "exit $?" >>"$out/render.stderr"
    set -e
    if [ -d "$work/site" ]; then mv "$work/site" "$out/site"; fi
    # What rendering wrote into the tree (chapter.lock) counts as output too.
    (cd "$tree" && find . -name chapter.lock -print0 | sort -z | xargs -0 -r sha256sum) >"$out/locks.txt"
}
for which in base head; do
    run "$which" real clone "$PWD"
    for fixture in basic course measure site; do
        run "$which" "$fixture" copy "tests/fixtures/$fixture"
    done
    run "$which" page page ""
    run "$which" broken-site broken-site ""
    run "$which" broken-measure broken-measure ""
done

if diff -r "$work/out-base" "$work/out-head"; then
    sites=$(find "$work/out-head" -path '*/site/*' -type f | wc -l)
    findings=$(cat "$work"/out-head/*/gate.json | grep -o '"code":' | wc -l)
    echo "same outputs: 8 trees, $sites site files, $findings findings, every gate report and render log identical"
else
    echo "outputs differ between $base and the work tree (above)" >&2
    exit 1
fi
