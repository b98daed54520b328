"""Robustness studies on dask.distributed: replay of the worst case, a killed worker, FMU errors,
resuming, bisection. Short horizons (2 laps), h = 10 ms, a 2-worker LocalCluster."""
from __future__ import annotations

import dataclasses
import math
import os
import signal
from pathlib import Path

import pytest

from harness.robustness import core, montecarlo, ranges
from harness.robustness.bisection import Bisection
from harness.robustness.cluster import TaskRunner, open_client
from harness.robustness.store import JsonLines

CONFIG = core.StudyConfig(laps=2, step=0.01)
#: Small ranges: masses +-3 % (they matter), the rest a little.
RANGES = {"a": (-0.1, 0.1), "c": (-0.1, 0.1), "m_p": (-0.03, 0.03), "m_b": (-0.03, 0.03), "b_f": (-0.2, 0.2),
          "I_p": (-0.5, 0.5), "I_b": (-0.5, 0.5)}


@pytest.fixture(scope="module", autouse=True)
def _free_cached_sessions():
    """Free the FMUs a probe run in this process cached (other tests count live instances)."""
    yield
    core.close_sessions()


@pytest.fixture(scope="module")
def client():
    if not os.path.isfile(CONFIG.ssp):
        pytest.skip("dist/ClosedLoop.ssp not built (run ./build.sh)")
    with open_client(workers=2, ssp=CONFIG.ssp) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


def test_worst_case_resimulated_alone_gives_the_saved_errors(client, tmp_path):
    result = montecarlo.run_montecarlo(client, CONFIG, RANGES, 6, seed=3, out_dir=tmp_path, progress=False)
    assert sorted(result.records) == list(range(6))
    assert all(r["status"] == "ok" for r in result.records.values())
    # the throughput the command prints: this run's samples, wall time and workers
    assert result.workers == 2 and sorted(result.computed) == list(range(6))
    assert 0 < result.wall < 120
    assert result.throughput().startswith(f"6 samples in {result.wall:.1f} s on 2 workers: {6 / result.wall:.1f} a second, "
                                          f"{3 / result.wall:.1f} per worker")
    worst = result.worst["pos"]
    assert worst["result"]["admissible"]
    assert worst["result"]["e_pos"] == max(r["result"]["e_pos"] for r in result.records.values()
                                           if r["result"]["admissible"])
    again = {"id": worst["id"], "result": core.fresh_run(CONFIG, worst["deltas"])}  # this process, a new master run
    for _, name, _ in montecarlo.WORST:
        assert abs(montecarlo.metric(again, name) - montecarlo.metric(worst, name)) <= 1e-9, name
    # and the worst phi case, replayed on the cluster by the study's own replay
    replays = montecarlo.replay_worst(client, CONFIG, result)
    assert set(replays) == set(result.worst)
    assert max(v["replay_diff"] for v in replays.values()) <= 1e-9
    nominal = core.simulate(CONFIG, fresh=True)
    assert worst["result"]["e_pos"] > nominal["e_pos"]  # the perturbations do matter
    # every worker instantiated the FMUs once and reset them between its samples
    per_worker = client.run(core.cached_sessions)
    assert len(per_worker) == 2
    assert all(list(v) == [str(Path(CONFIG.ssp).resolve())] for v in per_worker.values())
    assert sum(runs for v in per_worker.values() for runs in v.values()) >= 6
    assert max(runs for v in per_worker.values() for runs in v.values()) >= 2


def test_killed_worker_study_still_completes_with_every_sample(client, tmp_path):
    killed = []
    pids = client.run(os.getpid)  # {worker address: process id}

    def kill_one(record):
        if killed:
            return
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        if busy:
            killed.append(busy[0])
            os.kill(pids[busy[0]], signal.SIGKILL)  # the worker process dies mid-sample

    n = 8
    result = montecarlo.run_montecarlo(client, CONFIG, RANGES, n, seed=5, out_dir=tmp_path, progress=False,
                                       on_record=kill_one)
    assert killed, "no worker was busy to kill"
    assert sorted(result.records) == list(range(n))
    saved = list(JsonLines(tmp_path / montecarlo.SAMPLES_FILE))
    assert sorted(r["id"] for r in saved) == list(range(n))  # every sample saved exactly once
    assert all(r["status"] == "ok" and r["result"]["completed"] for r in saved)
    client.wait_for_workers(2, timeout=60)  # the nanny restarted the killed worker
    assert killed[0] not in client.scheduler_info()["workers"]


def test_fmu_error_in_a_sample_is_recorded_and_the_study_goes_on(client, tmp_path):
    # I_b down to -200 %: a negative body inertia, which the plant FMU refuses at initialisation
    bad_ranges = dict(RANGES, I_b=(-2.0, 0.0))
    n = 6
    result = montecarlo.run_montecarlo(client, CONFIG, bad_ranges, n, seed=1, out_dir=tmp_path, progress=False)
    assert sorted(result.records) == list(range(n))
    negative = {i for i, r in result.records.items() if r["deltas"]["I_b"] < -1.0}
    assert 0 < len(negative) < n, "the seed should give both kinds of samples"
    for i, r in result.records.items():
        if i in negative:
            assert r["status"] == "fmu-error"
            assert "I_b" in r["error"] and "fmi2ExitInitializationMode" in r["error"]
            assert not r["result"]["completed"]
        else:
            assert r["status"] == "ok" and r["result"]["admissible"]
    assert result.counts()["fmu-error"] == len(negative)
    assert result.worst["pos"]["id"] not in negative


class Interrupted(Exception):
    pass


def test_interrupted_study_resumes_from_its_saved_samples(client, tmp_path):
    n, stop_after = 6, 3

    def interrupt(record):
        if len(list(JsonLines(tmp_path / montecarlo.SAMPLES_FILE))) >= stop_after:
            raise Interrupted

    with pytest.raises(Interrupted):
        montecarlo.run_montecarlo(client, CONFIG, RANGES, n, seed=7, out_dir=tmp_path, progress=False,
                                  on_record=interrupt)
    path = tmp_path / montecarlo.SAMPLES_FILE
    before = path.read_bytes()
    first = [r["id"] for r in JsonLines(path)]
    assert len(first) == stop_after
    with path.open("ab") as f:  # a line cut off by a kill mid-write
        f.write(b'{"id": 99, "stat')
    result = montecarlo.run_montecarlo(client, CONFIG, RANGES, n, seed=7, out_dir=tmp_path, progress=False)
    assert sorted(result.computed) == sorted(set(range(n)) - set(first))  # nothing saved was recomputed
    assert result.throughput().startswith(f"{n - stop_after} samples in ")  # this run's, not the loaded ones
    assert path.read_bytes().startswith(before)
    ids = [r["id"] for r in JsonLines(path)]
    assert sorted(ids) == list(range(n))
    # the same samples as an uninterrupted study would draw
    for i, r in result.records.items():
        assert r["deltas"] == montecarlo.sample_deltas(RANGES, 7, i)
    # other settings refuse to mix with these samples
    with pytest.raises(ValueError, match="other settings"):
        montecarlo.run_montecarlo(client, CONFIG, RANGES, n, seed=8, out_dir=tmp_path, progress=False)


def test_a_failing_task_is_retried_then_recorded_as_failed(client):
    runner = TaskRunner(client, retries=1, progress=False)
    runner.submit("bad", core.simulate, CONFIG, {"g": 0.1})  # g is not perturbable: ValueError in the task
    runner.submit("good", core.plant_parameters, {"m_b": 0.1})
    stale = core.StudyConfig(laps=2, ssp_digest="0" * 64)  # FMUs rebuilt since the study started
    runner.submit("stale", core.simulate, stale, {})
    out = {tag: (value, error) for tag, value, error in runner}
    assert out["bad"][0] is None and out["bad"][1].startswith("ValueError: not perturbable: g")
    assert out["stale"][0] is None and out["stale"][1].startswith("SspChanged:")
    assert CONFIG.pinned().ssp_digest == core.ssp_digest(CONFIG.ssp) and len(CONFIG.pinned().ssp_digest) == 64
    assert out["good"] == ({"plant.m_b": 5.5}, None)


def test_ranges_bisection_finds_a_verified_boundary(client, tmp_path):
    searches = ranges.run_ranges(client, CONFIG, ["m_b", "I_b"], resolution=0.01, cap_plus=0.2,
                                 cap_minus={"m_b": 0.2, "I_b": 0.5}, progress=False,
                                 probes_file=tmp_path / "p.jsonl")
    plus = searches["m_b"]["+"]
    assert not plus.capped and 0.0 < plus.value < 0.2
    assert plus.hi - plus.value <= 0.01
    good = {x: ok for x, ok, _ in plus.probes}
    assert good[plus.hi] is False and (plus.value == 0.0 or good[plus.value] is True)
    assert searches["I_b"]["+"].capped and searches["I_b"]["-"].capped
    rows = ranges.table_rows(searches, CONFIG)
    csv_path, md_path = ranges.write_tables(rows, CONFIG, tmp_path)
    assert "m_b" in md_path.read_text() and csv_path.is_file()
    assert len(list(JsonLines(tmp_path / "p.jsonl"))) == sum(len(b.probes) for p in searches.values() for b in p.values())


def test_the_whole_run_threshold_is_calibrated_on_the_cluster(client):
    """``ranges --criterion whole-run`` first runs the nominal probe for its threshold."""
    whole = ranges.calibrate(client, dataclasses.replace(CONFIG, criterion="whole-run"))
    assert whole.pos_threshold == (1.0 + core.WHOLE_RUN_MARGIN) * core.simulate(CONFIG)["e_pos"]
    assert ranges.calibrate(client, CONFIG) is CONFIG


def test_bisection_alone():
    boundary = 0.3737
    b = Bisection("x", 0.0, 9.0, 1e-3)
    while (x := b.next_value()) is not None:
        b.update(x, x <= boundary)
    assert boundary - 1e-3 <= b.value <= boundary < b.hi and not b.capped
    assert len(b.probes) <= b.expected_probes()
    c = Bisection("y", 0.0, 9.0, 1e-3)
    c.update(c.next_value(), True)
    assert c.done and c.capped and c.value == 9.0
    g = Bisection("z", 1e-3, 1e3, 1e-3, geometric=True)
    while (x := g.next_value()) is not None:
        g.update(x, x <= 2.5)
    assert 2.5 / 1.001 <= g.value <= 2.5


def test_store_skips_a_cut_off_line(tmp_path):
    store = JsonLines(tmp_path / "s.jsonl")
    store.append({"id": 0, "x": math.nan})
    with store.path.open("ab") as f:
        f.write(b'{"id": 1')
    assert [r["id"] for r in store] == [0]
    assert store.repair() == len(b'{"id": 1')
    store.append({"id": 2})
    assert [r["id"] for r in store] == [0, 2]
    assert math.isnan(next(iter(store))["x"])


# ----------------------------------------------------------------------------- criteria and sets
def test_whole_run_criterion_sees_the_start_transient():
    """The reference starts moving at 0.5 m/s while the vehicle is at rest: a body 0.5 % heavier
    sinks further at the start (whole-run peak above the threshold) though its final lap is fine;
    2 % lighter sinks less and its steady offset stays below the nominal peak."""
    nominal = core.simulate(CONFIG)
    whole = core.whole_run_threshold(dataclasses.replace(CONFIG, criterion="whole-run"), nominal)
    assert whole.pos_threshold == (1.0 + core.WHOLE_RUN_MARGIN) * nominal["e_pos"]
    assert core.simulate(whole)["admissible"]
    heavier = {"m_b": 0.005}
    assert core.simulate(CONFIG, heavier)["admissible"]
    late = core.simulate(whole, heavier)
    assert not late["admissible"] and late["e_pos"] > whole.pos_threshold
    assert late["e_pos"] == late["e_pos_laps"][0]  # the peak is the start-up transient
    assert core.simulate(whole, {"m_b": -0.02})["admissible"]
    with pytest.raises(ValueError, match="criterion must be one of final-lap, whole-run"):
        core.StudyConfig(criterion="final")


def test_study_sets_reach_every_probe():
    """--set controller.integral_action=1: a 3 % heavier body leaves no final-lap offset."""
    heavier = {"m_b": 0.03}
    paper = core.simulate(CONFIG, heavier)
    integral = core.simulate(dataclasses.replace(CONFIG, sets=(("controller.integral_action", 1.0),)), heavier)
    assert integral["e_pos_laps"][-1] < 0.05 * paper["e_pos_laps"][-1]


@pytest.mark.parametrize("assignment, message", [
    ("plant.m_b=5.5", "the studies perturb the plant's m_b themselves"),
    ("controller.integral_action=yes", "expected a number or true/false"),
    ("plant.max_step=0.001", "the study's sub-step is --max-step"),
])
def test_study_refuses_bad_sets(assignment, message, capsys, tmp_path):
    from harness.commands.cli import main

    assert main(["robustness", "ranges", "--set", assignment, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


# ----------------------------------------------------------------------------- the plant's sub-step
def test_max_step_reaches_the_plant_and_changes_no_verdict():
    """The study's default sub-step (10 ms, one RK4 step per communication step) against the plant
    FMU's own 1 ms: the runs differ (the value reaches the plant), every metric by far less than
    the tables' 4 digits, and no verdict (benchmarks/study_max_step.py measures 200 samples)."""
    fine = dataclasses.replace(CONFIG, max_step=1e-3)
    compared = 0
    assert CONFIG.max_step == 0.01 and CONFIG.parameters()[core.MAX_STEP] == 0.01
    for deltas in ({}, {"m_b": 0.02, "c": 0.5}, {"m_p": -0.04, "b_f": -0.8}, {"a": -0.6, "I_p": 3.0}):
        coarse, reference = core.simulate(CONFIG, deltas), core.simulate(fine, deltas)
        assert coarse["e_pos"] != reference["e_pos"], deltas
        for key in ("admissible", "stable", "singular", "status"):
            assert coarse[key] == reference[key], (deltas, key)
        if reference["admissible"]:  # what the worst cases rank (inadmissible ones are counted)
            compared += 1
            for key in ("e_pos_laps", "e_phi_laps"):
                assert coarse[key] == pytest.approx(reference[key], rel=0, abs=1e-7), (deltas, key)
    assert compared == 3 and not reference["admissible"]  # the last one: an error bound


def test_a_study_saved_without_max_step_ran_the_plants_own():
    saved = CONFIG.to_dict()
    assert saved["max_step"] == 0.01 and core.StudyConfig.from_dict(saved) == CONFIG
    del saved["max_step"]  # a study saved before the field existed
    old = core.StudyConfig.from_dict(saved)
    assert old.max_step is None and core.MAX_STEP not in old.parameters()
    with pytest.raises(ValueError, match="max_step must be finite and > 0"):
        core.StudyConfig(max_step=0.0)


def test_a_resumed_study_with_another_max_step_is_refused(client, tmp_path):
    montecarlo.run_montecarlo(client, CONFIG, RANGES, 1, seed=2, out_dir=tmp_path, progress=False)
    with pytest.raises(ValueError, match=r"\(config differ\)"):
        montecarlo.run_montecarlo(client, dataclasses.replace(CONFIG, max_step=1e-3), RANGES, 2, seed=2,
                                  out_dir=tmp_path, progress=False)


def test_a_failing_sample_in_a_batch_leaves_the_others():
    """Samples share a task (montecarlo.BATCH_MAX); one that raises is recorded failed alone."""
    out = montecarlo.simulate_samples(CONFIG, [{"m_b": 0.01}, {"g": 0.1}, {}], retries=1)
    assert [error is None for _, error in out] == [True, False, True]
    assert out[1][1].startswith("ValueError: not perturbable: g")
    assert out[0][0]["admissible"] and out[2][0] == core.simulate(CONFIG) | {"wall_time": out[2][0]["wall_time"]}
    assert montecarlo.batch_size(1000, 2) == montecarlo.BATCH_MAX and montecarlo.batch_size(10, 2) == 1


def test_the_cluster_runs_with_the_study_config(client):
    """The workers run without the profiler and with the slower wake-ups of cluster.CLUSTER_CONFIG
    (what the study's throughput was measured with), and so does the scheduler's event loop tick;
    after the module's killed-worker test, the worker its nanny restarted too."""
    import dask

    from harness.robustness.cluster import CLUSTER_CONFIG

    def config():
        return {key: dask.config.get(key) for key in CLUSTER_CONFIG}

    def tick_ms(dask_worker=None, dask_scheduler=None):
        return (dask_worker or dask_scheduler).periodic_callbacks["tick"].callback_time

    per_worker = client.run(config)
    assert len(per_worker) == 2 and all(values == CLUSTER_CONFIG for values in per_worker.values())
    assert set(client.run(tick_ms).values()) == {500}
    assert client.run_on_scheduler(tick_ms) == 500  # 20 ms is Dask's default
