"""The command line the timing scripts share: ``[--quick] [--json]``, then their numbers.

Each script (``bench_touchdown.py``, ``bench_walker.py``, ``bench_adaptive.py``)
has a ``measure(quick)`` returning its numbers as a dict and a
``report(results)`` rendering them as text; :func:`run` is its ``main``.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable


def run(
    doc: str,
    measure: Callable[[bool], dict],
    report: Callable[[dict], str],
    quick_help: str = "fewer repetitions (a smoke run)",
) -> None:
    """Parse ``--quick`` and ``--json``, measure, and print the report (or the numbers as JSON).

    Args:
        doc: the script's docstring; its first line describes the command.
        measure: the numbers, given whether to take the quick (smoke) run.
        report: the numbers as text.
        quick_help: what ``--quick`` shortens, for ``--help``.
    """
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = parser.parse_args()
    results = measure(args.quick)
    print(json.dumps(results, indent=2) if args.json else report(results))
