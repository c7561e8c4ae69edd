"""Kill rate per module of the last ``mutmut run`` (``make mutation``).

mutmut 3 keeps one ``<source>.meta`` JSON file per mutated module under ``mutants/``, with
the exit code of the test run of every mutant. This prints, per module, how many mutants
were killed (a test failed), timed out (counted as killed, as mutmut does), survived, or
had no test calling the mutated function, and the kill rate ``(killed + timeout) /
(total − skipped − not checked)``. ``--survivors`` lists the surviving mutants
(``mutmut show NAME`` prints the diff of one).

A survivor no test should kill is classified in ``tests/mutation_survivors.toml`` (its
mutmut name, the class and why: an equivalent mutant, or one that differs only at an
exact floating-point boundary, …). The report counts the classified survivors per module
and the kill rate without them; ``--survivors`` marks each survivor with its class, or as
unclassified, and ``--fail-unclassified`` fails while any module below 90 % has an
unclassified survivor (issue 26: "≥ 90 % or each survivor classified").

Usage: ``python tools/mutation_report.py [--survivors] [--fail-under PERCENT]
[--fail-unclassified]``
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections import Counter
from pathlib import Path

# mutmut's own mapping (mutmut.stats.status_by_exit_code), repeated so that the report
# does not depend on mutmut's internals: 1 and 3 are test failures, 0 a clean pass.
STATUS = {
    0: "survived",
    1: "killed",
    3: "killed",
    5: "no tests",
    33: "no tests",
    34: "skipped",
    36: "timeout",
    37: "type check",
    24: "timeout",
    -24: "timeout",
    152: "timeout",
    255: "timeout",
    -9: "segfault",
    -11: "segfault",
    None: "not checked",
}
COLUMNS = ("killed", "timeout", "survived", "no tests", "not checked", "other")
#: Below this kill rate every survivor must be classified (issue 26).
TARGET_RATE = 90.0
CLASSIFIED = Path(__file__).resolve().parent.parent / "tests" / "mutation_survivors.toml"


def classified(path: Path = CLASSIFIED) -> dict[str, str]:
    """``{mutant name: "class: reason"}`` of the survivors no test should kill."""
    if not path.exists():
        return {}
    return dict(tomllib.loads(path.read_text())["survivors"])


def load(root: Path) -> dict[str, dict[str, str]]:
    """Status of every mutant, per module (``fttools.model.arm`` …), from the ``.meta`` files."""
    out = {}
    for meta in sorted(root.rglob("*.py.meta")):
        source = meta.relative_to(root).with_suffix("").with_suffix("")
        parts = source.parts[1:] if source.parts[0] == "src" else source.parts
        data = json.loads(meta.read_text())
        out[".".join(parts)] = {
            key: STATUS.get(code, "other") for key, code in data["exit_code_by_key"].items()
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path("mutants"), help="mutmut's tree")
    parser.add_argument("--survivors", action="store_true", help="list surviving mutants")
    parser.add_argument("--fail-under", type=float, default=None, metavar="PERCENT")
    parser.add_argument(
        "--fail-unclassified",
        action="store_true",
        help=f"fail while a module below {TARGET_RATE:g} %% has an unclassified survivor",
    )
    parser.add_argument("--classified", type=Path, default=CLASSIFIED, help="classified survivors")
    args = parser.parse_args(argv)
    results = load(args.root)
    if not results:
        print(f"no mutmut results under {args.root}/: run 'make mutation' first")
        return 1
    known = classified(args.classified)
    header = (
        f"{'module':<28}{'total':>7}"
        + "".join(f"{c:>13}" for c in COLUMNS)
        + f"{'kill %':>9}{'classified':>12}{'without':>9}"
    )
    print(header)
    print("-" * len(header))
    worst, open_modules = 100.0, []
    for module, statuses in results.items():
        count = Counter(s if s in COLUMNS or s == "skipped" else "other" for s in statuses.values())
        # Mutants not run yet (an interrupted run) are left out of the rate, which the
        # "not checked" column then qualifies.
        tested = len(statuses) - count["skipped"] - count["not checked"]
        killed = count["killed"] + count["timeout"]
        rate = 100.0 * killed / tested if tested else float("nan")
        worst = min(worst, rate) if tested else worst
        alive = [k for k, s in statuses.items() if s in ("survived", "no tests")]
        n_known = sum(name in known for name in alive)
        rest = tested - n_known
        without = 100.0 * killed / rest if rest else float("nan")
        if tested and rate < TARGET_RATE and n_known < len(alive):
            open_modules.append(module)
        cells = "".join(f"{count[c]:>13}" for c in COLUMNS)
        print(f"{module:<28}{len(statuses):>7}{cells}{rate:>9.1f}{n_known:>12}{without:>9.1f}")
    if args.survivors:
        for module, statuses in results.items():
            names = [k for k, s in statuses.items() if s in ("survived", "no tests")]
            if names:
                print(f"\n{module}: {len(names)} not killed")
                for name in names:
                    print(f"  {name}  ({statuses[name]}; {known.get(name, 'unclassified')})")
    status = 0
    if args.fail_under is not None and worst < args.fail_under:
        print(f"\nkill rate {worst:.1f} % is below {args.fail_under:g} %")
        status = 1
    if args.fail_unclassified and open_modules:
        print(f"\nbelow {TARGET_RATE:g} % with unclassified survivors: {', '.join(open_modules)}")
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
