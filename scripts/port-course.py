#!/usr/bin/env python3
"""Port a course laid out as `<dirs>/<chapter>/meta.yaml` (+ `prose/chapter.md` and an
artifact) into a chapterkit tree, as an author would, to see what the gate says of it.

    scripts/port-course.py GIT_DIR OUT_DIR [--rev REV]

GIT_DIR is a git repository (a bare mirror works); its tree at REV (default HEAD) is
written to OUT_DIR, each chapter directory is linked as `chapter/<name>`, and each
meta.yaml is rewritten: keys chapterkit does not know go under `extra:`, an objective
YAML read as a map is written back as the text it was. Nothing else changes. Then run
`chapterkit check --format json` in OUT_DIR. Needs PyYAML.
"""
import argparse
import os
import subprocess
import sys
import tarfile
import io

import yaml

KNOWN = {
    "id", "title", "artifact", "objectives", "subtitle", "course", "phase",
    "allow_imports", "measure", "keep", "default_seed", "literals", "experiments", "extra",
}


def as_text(value):
    """An objective YAML read as a map (`a: b`) or as a number, back to its text."""
    if isinstance(value, dict):
        return ", ".join(f"{k}: {as_text(v)}" for k, v in value.items())
    return str(value)


def port_meta(path):
    with open(path, encoding="utf-8") as f:
        meta = yaml.safe_load(f) or {}
    out = {k: v for k, v in meta.items() if k in KNOWN}
    extra = dict(out.get("extra") or {})
    extra.update({k: v for k, v in meta.items() if k not in KNOWN})
    if extra:
        out["extra"] = extra
    out["objectives"] = [as_text(o) for o in out.get("objectives") or []]
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(out, f, sort_keys=False, allow_unicode=True, width=10_000)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("git_dir")
    parser.add_argument("out_dir")
    parser.add_argument("--rev", default="HEAD")
    args = parser.parse_args()
    archive = subprocess.run(
        ["git", "--git-dir", args.git_dir, "archive", "--format=tar", args.rev],
        check=True, capture_output=True,
    ).stdout
    os.makedirs(args.out_dir, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(args.out_dir, filter="data")
    links = os.path.join(args.out_dir, "chapter")
    os.makedirs(links, exist_ok=True)
    count = 0
    for dirpath, dirnames, filenames in os.walk(args.out_dir):
        dirnames.sort()
        if os.path.abspath(dirpath).startswith(os.path.abspath(links)):
            continue
        if "meta.yaml" in filenames and os.path.isdir(os.path.join(dirpath, "prose")):
            port_meta(os.path.join(dirpath, "meta.yaml"))
            name = os.path.basename(dirpath)
            target = os.path.relpath(dirpath, links)
            link = os.path.join(links, name)
            if not os.path.lexists(link):
                os.symlink(target, link)
            count += 1
    print(f"{count} chapters linked under {links}", file=sys.stderr)


if __name__ == "__main__":
    main()
