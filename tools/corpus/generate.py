#!/usr/bin/env python3
"""Writes the regression corpus of the native and Clarabel backends (and of the CLI) with its references.

usage (from the workspace root):
    python3 -m venv tools/corpus/.venv
    tools/corpus/.venv/bin/pip install -r tools/corpus/requirements.txt
    tools/corpus/.venv/bin/python tools/corpus/generate.py            # writes the corpus
    tools/corpus/.venv/bin/python tools/corpus/generate.py --check    # regenerates and compares

The problems come from `families.py` (pure Python, seeded by --seed: the same bytes everywhere), their
references from `reference.py` (Clarabel, an mpmath face solve, a KKT check, DAQP; a Farkas certificate for
the infeasible ones). Each file is a problem file the project reads (crates/nmr-control-optimizer/src/
problem_file.rs) with `expected` (status, objective, x, x_kind, x_tol, and x_digits for the accuracy subset;
contradiction for the infeasible ones) and `meta` (how the reference was confirmed). `_index.txt` lists them.
"""
import argparse
import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import families  # noqa: E402
import reference  # noqa: E402

DEFAULT_OUT = os.path.join(HERE, "..", "..", "crates", "nmr-control-optimizer", "tests", "corpus")
DEFAULT_SEED = 17


def file_text(p, expected, meta):
    doc = {"name": p["name"], "family": p["family"]}
    for key in ("C", "d", "A", "b", "E", "f"):
        doc[key] = p[key]
    for key in ("lower", "upper"):
        if p[key] is not None:
            doc[key] = p[key]
    doc["expected"] = expected
    doc["meta"] = meta
    return json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n"


def index_line(p, expected, meta):
    obj = f"{expected['objective']:.10g}" if "objective" in expected else "-"
    kind = expected.get("x_kind", expected.get("contradiction"))
    return (
        f"{p['name']:36} {p['family']:30} {expected['status']:10} {kind:12} n={meta['n']:<3} "
        f"mA={meta['rows_A']:<3} mE={meta['rows_E']:<2} obj={obj} by={','.join(meta['confirmed_by'])}"
    )


def generate(seed, out):
    os.makedirs(out, exist_ok=True)
    lines, failed = [], []
    for p in families.build_all(seed):
        try:
            expected, meta = reference.reference(p)
        except reference.ReferenceError as err:
            failed.append(f"{p['name']}: {err}")
            continue
        meta["seed"] = seed
        with open(os.path.join(out, p["name"] + ".json"), "w") as fh:
            fh.write(file_text(p, expected, meta))
        lines.append(index_line(p, expected, meta))
        print(lines[-1], flush=True)
    with open(os.path.join(out, "_index.txt"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return failed


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--check", action="store_true", help="regenerate into a temporary folder and compare")
    args = ap.parse_args()
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            failed = generate(args.seed, tmp)
            names = sorted(os.listdir(tmp))
            differ = [
                n for n in names
                if not os.path.exists(os.path.join(args.out, n))
                or open(os.path.join(tmp, n)).read() != open(os.path.join(args.out, n)).read()
            ]
            extra = sorted(set(os.listdir(args.out)) - set(names) - {"README.md"})
        print(f"{len(names) - len(differ)} identical, {len(differ)} differ: {differ}; not generated: {extra}")
        sys.exit(1 if failed or differ or extra else 0)
    failed = generate(args.seed, args.out)
    for f in failed:
        print("REFERENCE FAILED:", f, file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
