"""Fill numba's disk cache during set-up, on the core that lifelib's compile leaves idle.

`make install` ends with two one-core jobs: lifelib compiling its C++ for b3s23 (~47 s of one
core with g++) and this, beside it. Each case below runs once, quick, on the reference engine,
and nothing is kept but what numba writes to its cache (the same files and signatures the tests
and the report then load instead of compiling: a kernel is keyed by its argument types, and these
are the shipped cases' own runs). The cases are those with the most compilation per second of
running, ~46 s of one core on a 2-vCPU AMD EPYC (2026-12-25): the FHP and HPP bit-sliced kernels
(~19 s), the Life sweep down the rows (~9-18 s), the 2D SPH force loop of the chapter's model
(~7 s), MPM's P2G/G2P (~7-11 s) and the D2Q9 BGK run with walls (~5 s). A case that fails here
fails in the tests again, with its reason: here it only prints a line.

  python -m partival.validate.warm [--while PID] [case ...]

--while PID: start no further case once process PID has ended (lifelib's build: what runs
after it runs alone, and the tests would spend the same core-seconds on two cores).
"""
from __future__ import annotations

import sys
import time

CASES = ("lattice_gas.couette_fhp1", "lattice_gas.shear_hpp", "automata.soup_torus", "sph.taylor_green", "mpm.bar",
         "lbm.couette")


def _alive(pid: int) -> bool:
    """Whether process pid runs (Linux /proc; an ended child its parent has not yet reaped is a
    zombie: not running)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def main(argv=None) -> int:
    from . import adapters, cases
    argv = list(argv or [])
    beside = None
    if argv[:1] == ["--while"] and len(argv) > 1 and argv[1].isdigit():
        beside, argv = int(argv[1]), argv[2:]
    engine = adapters.get("reference")
    for name in (argv or CASES):
        if beside is not None and not _alive(beside):
            print(f"warm: process {beside} has ended; {name} and the rest compile where they are used",
                  file=sys.stderr)
            break
        t0 = time.perf_counter()
        try:
            engine.run(cases.load(name, {}, True))
            print(f"warm: {name} compiled and ran in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        except Exception as e:  # the tests report it; set-up goes on
            print(f"warm: {name} failed ({type(e).__name__}: {e})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
