"""pystencils' compiled-module cache answers from any checkout: the compiler's -I flags name
version-keyed copies of the packages' headers (lbmpy_engine.stable_includes), not this .venv."""
import filecmp
import importlib.util
import shutil
import sys

import pytest

pytestmark = pytest.mark.skipif(importlib.util.find_spec("lbmpy") is None, reason="lbmpy is not installed")


def _same_tree(a, b) -> bool:
    cmp = filecmp.dircmp(a, b)
    return (not cmp.left_only and not cmp.right_only and not cmp.diff_files
            and all(_same_tree(f"{a}/{d}", f"{b}/{d}") for d in cmp.common_dirs))


def test_two_checkouts_give_the_compiler_the_same_include_flags(tmp_path, monkeypatch):
    import numpy as np
    from importlib import metadata

    from partival.validate.adapters import lbmpy_engine as L
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(L, "_INCLUDES", {})
    here = np.get_include()
    rel = here.split("site-packages/")[1]
    other = tmp_path / "elsewhere" / ".venv" / "lib" / "site-packages" / rel  # a second checkout's copy
    shutil.copytree(here, other)
    a, b = L._stable_dir(here), L._stable_dir(str(other))
    assert a == b, (a, b)
    assert a.startswith(str(tmp_path / "cache" / "partival" / "include" / f"numpy-{metadata.version('numpy')}"))
    assert _same_tree(here, a)  # the same headers: the same compiled code
    outside = str(tmp_path / "not-a-package")
    assert L._stable_dir(outside) == outside  # nothing to key it by: left as it is

    L.stable_includes()
    L.stable_includes()  # idempotent: wrapped once
    from pystencils.jit.cpu.compiler_info import CompilerInfo
    flags = CompilerInfo.get_default().include_flags([here, sys.prefix + "/include"])
    assert flags == [f"-I{a}", f"-I{sys.prefix}/include"], flags


def _build_and_count(spec) -> int:
    """In a child: build the step, return how many compiled modules the (redirected) cache holds."""
    import glob
    import os

    from partival.validate.adapters import lbmpy_engine as L
    L.build_step(spec)
    return len(glob.glob(os.path.join(os.environ["XDG_CACHE_HOME"], "pystencils", "cpujit", "*.so")))


def test_the_same_step_in_another_process_compiles_nothing(tmp_path, monkeypatch):
    from partival.validate import cases
    from partival.validate.adapters import lbmpy_engine as L
    from partival.validate.adapters.child import run_isolated
    spec = L.spec_of(cases.load("lbm.taylor_green", {"geometry.dx": 0.125}))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    counts = []
    for seed in ("1", "2"):  # fresh children: other hash salts, other memory addresses
        monkeypatch.setenv("PYTHONHASHSEED", seed)
        counts.append(run_isolated(_build_and_count, spec, timeout=300))
    assert counts[0] > 0 and counts[1] == counts[0], counts
