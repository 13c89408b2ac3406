"""Performance-related code paths (not timings, which `make bench` measures): the SciPy
baseline solves the same problem, the sweep's scheduling keeps every result, and the dask
backend gives the same surfaces as local processes."""


import numpy as np
import pytest
from conftest import REDUCED, reduced_config

import design.config
from design.bench import ScipyProblem, bench_points
from design.cli import main as cli_main
from design.tuning.sweep import row_chains, sweep_axes

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_scipy_baseline_is_the_same_problem(axis, request):
    """The baseline's objective (solve_ivp, adaptive RK45) and constraint agree with the
    CasADi graph's (fixed-step RK4) at the same gains and plant: same problem, different
    integrators, so J agrees to the RK4 step's accuracy and g exactly."""
    cfg = request.getfixturevalue(f"{axis}_cfg")
    problem = request.getfixturevalue(f"{axis}_problem")
    baseline = ScipyProblem(cfg)
    gains = np.where(problem.fixed, problem.lbx, np.asarray(cfg.solver.starts[0], float))
    for x in bench_points(cfg)[1::2]:  # X2 != 0: the luggage's offset torque is in play
        j_casadi, j_scipy = problem.objective(gains, x), baseline.objective(gains, x)
        assert j_scipy == pytest.approx(j_casadi, rel=1e-6)
        # the same constraints: the nominal loop's Ms bound and the corners the NLP constrains from its start
        nominal = np.min(problem._loop_g(gains, x, problem.constants, 1.0, np)) - 1 / cfg.max_sensitivity_at(x[2]) ** 2
        slots = problem.corner_margins(gains, x)[list(problem.start_slots())]
        assert baseline.constraint(gains, x).min() == pytest.approx(min(nominal, slots.min()), abs=1e-12)
    # and the objective responds to the gains (not a constant)
    assert baseline.objective(gains * [1, 1, 1.2], x) != pytest.approx(j_scipy, rel=1e-4)


def test_half_row_chains_cover_the_row_in_warm_start_order():
    for n in (1, 2, 5, 41):
        for known in (frozenset(), frozenset(range(0, n, 2))):  # none, or every other point (a denser grid)
            middle, *sides = row_chains(n, known)
            chains = middle + [c for side in sides for c in side]
            assert sorted(i for c in chains for i, _ in c) == sorted(set(range(n)) - known)  # each unknown point once
            mid = n // 2
            assert middle == ([] if mid in known else [[(mid, None)]])
            for chain in (c for side in sides for c in side):
                seen = {mid} | known
                for index, warm in chain:  # each point starts from a point known or solved before it
                    assert warm in seen and abs(index - warm) == 1
                    seen.add(index)
            if known:  # every gap is a chain of one point
                assert all(len(c) == 1 for side in sides for c in side)


def test_one_pool_for_both_axes_equals_separate_sweeps(reduced_run, reduced_configs):
    """The session's run (both axes in one pool of workers) gives the table of a sweep of the
    roll axis alone, without a cache (pitch alone, from the command line: test_reliability's
    cold-run test)."""
    together = {axis: r["table"] for axis, r in reduced_run[2].items()}
    for cfg in reduced_configs[1:]:
        alone = sweep_axes([cfg], n_jobs=2, cache=None, progress=False)[cfg.axis]
        cols = ["level", "x2", "x3", "kp", "ki", "kd", "objective", "iterations"]
        assert together[cfg.axis][cols].equals(alone[cols])
        assert len(alone) == 15 and alone["success"].all()
    with pytest.raises(ValueError, match="axis names must differ"):
        sweep_axes([reduced_configs[0], reduced_configs[0]], cache=None, progress=False)


def test_dask_backend_gives_the_same_surfaces(tmp_path, monkeypatch, reduced_run):
    """The CLI on a distributed.LocalCluster writes the surfaces of the session's local run."""
    distributed = pytest.importorskip("distributed")
    original = design.config.load_axis
    monkeypatch.setattr(design.config, "load_axis",
                        lambda a: reduced_config("pitch", **REDUCED["pitch"]) if a == "pitch" else original(a))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        code = cli_main(["surfaces", "--axis", "pitch", "--out", str(tmp_path / "dask"), "--no-cache",
                         "--backend", "dask", "--scheduler", cluster.scheduler_address])
        # the work ran on the cluster: 3 levels = 3 middle points + 3 half-rows X2 > 0 (X2 < 0: mirrors)
        ran = {k: dict(v.state_counts) for k, v in cluster.scheduler.task_prefixes.items() if "_chain_task" in k}
    assert code == 0
    assert sum(c.get("memory", 0) for c in ran.values()) == 6, ran
    assert (tmp_path / "dask" / "pitch.json").read_bytes() == (reduced_run[0] / "pitch.json").read_bytes()
    assert (tmp_path / "dask" / "pitch_points.csv").exists()


def test_dask_backend_needs_a_scheduler(capsys):
    assert cli_main(["surfaces", "--axis", "pitch", "--backend", "dask"]) == 2
    assert "--scheduler" in capsys.readouterr().err
