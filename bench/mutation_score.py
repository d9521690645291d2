"""Mutation score per module from mutmut's results (``make mutation`` runs it after mutmut).

score = killed / (killed + survived + no tests + timeout): a timeout counts as killed by mutmut's
convention, and is shown apart. Lists the survivors (``mutmut show NAME`` prints the diff).
"""

from __future__ import annotations

import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

KILLED = {1, 3, 37}
TIMEOUT = {-24, 24, 152, 255, 36}


def main(root: str = "mutants") -> int:
    per: dict[str, Counter[str]] = defaultdict(Counter)
    survivors: dict[str, list[str]] = defaultdict(list)
    for meta in sorted(Path(root).rglob("*.py.meta")):
        module = str(meta.relative_to(root))[: -len(".meta")]
        try:
            codes = json.loads(meta.read_text())["exit_code_by_key"]
        except (json.JSONDecodeError, KeyError):
            print(f"{meta}: unreadable (mutmut still writing?)", file=sys.stderr)
            continue
        for key, code in codes.items():
            kind = ("killed" if code in KILLED else "timeout" if code in TIMEOUT
                    else "survived" if code == 0 else "no tests" if code in (5, 33)
                    else "not checked" if code is None else f"other({code})")
            per[module][kind] += 1
            if kind in ("survived", "no tests"):
                survivors[module].append(key)
    if not per:
        print(f"no mutmut results under {root}/", file=sys.stderr)
        return 1
    for module, c in per.items():
        done = c["killed"] + c["timeout"] + c["survived"] + c["no tests"]
        score = (c["killed"] + c["timeout"]) / done if done else float("nan")
        print(f"{module}: {score:6.1%} of {done} mutants killed "
              f"({c['killed']} killed, {c['timeout']} timeouts, {c['survived']} survived, "
              f"{c['no tests']} without tests, {c['not checked']} not checked)")
    for module, keys in survivors.items():
        print(f"\nsurvivors in {module}:")
        for k in keys:
            print("  ", k)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
