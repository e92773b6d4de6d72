"""The shipped cases, each loaded once a process: a load checks every override and every name
(~10-20 ms a case), and tests/test_cases.py (at collection, for its parameters, and in its three
tests), test_forced_engines.py, test_coverage.py and test_hostile_budgets.py load the same
cases, in full and in quick mode, in every pytest-xdist worker. A Scene is frozen all the way
down (partival.reference.scene._freeze; override() returns a new one), so a test that shares one
can change nothing another test reads. A load that raises is not kept: each test asking for it
raises again."""
import functools

from partival.validate import cases

IDS = sorted(cases.discover())


@functools.lru_cache(maxsize=None)
def load(cid: str, quick: bool = False):
    """cases.load(cid, quick=quick), once a process."""
    return cases.load(cid, quick=quick)
