"""The set-up's warm-up (partival.validate.warm): it runs the named cases on the reference engine
and fills numba's disk cache; a case that fails is a line on stderr, never a failed set-up."""
from partival.validate import cases, warm


def test_the_warm_up_runs_its_cases_and_a_failing_one_is_only_reported(capsys):
    assert set(warm.CASES) <= set(cases.discover())  # the shipped cases it names exist
    assert warm.main(["mass_spring.harmonic", "no.such_case"]) == 0
    err = capsys.readouterr().err
    assert "warm: mass_spring.harmonic compiled and ran in" in err
    assert "warm: no.such_case failed (SceneError: no.such_case: unknown case id" in err


def test_beside_an_ended_process_the_warm_up_starts_no_case(capsys):
    import subprocess
    import sys
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    done = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        done.wait()
        assert warm.main(["--while", str(done.pid), "mass_spring.harmonic"]) == 0
        err = capsys.readouterr().err
        assert f"process {done.pid} has ended" in err and "compiled and ran" not in err
        assert warm.main(["--while", str(live.pid), "mass_spring.harmonic"]) == 0
        assert "warm: mass_spring.harmonic compiled and ran in" in capsys.readouterr().err
    finally:
        live.kill()
        live.wait()
