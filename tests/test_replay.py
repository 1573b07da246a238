"""Rerun views of a run (issue 12): `simpilot replay` of a log into an .rrd read back with Rerun's own
reader, the streaming log reader under it, the web viewer, clean failures, and the live sink."""

import argparse
import socket
import urllib.request
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from simpilot import runner
from simpilot.commands import replay as replay_command
from simpilot.errors import SimpilotError, SimulationError
from simpilot.loop import Loop
from simpilot.pilots.null import NullPilot
from simpilot.sinks import mcap_log
from simpilot.sinks.mcap_log import LogReadError, McapLog, read_log, stream_log
from simpilot.sinks.poses import z_up
from simpilot.task import load_task
from simpilot.viewers.rerun_live import RerunLive
from simpilot.viewers.rerun_replay import Replay
from simpilot.cockpit.hud_spec import MIL_PER_DEG
from tests.conftest import ROOT, SMALL, TASK

A4 = ROOT / "tasks" / "a4_windup_turn.toml"
N_REPLICAS, SEED, DURATION_S = 6, 2, 3.0
N_TICKS = 300
ERRORS, CONTROLS, DISTURBANCE = ["mu_error_deg", "lambda_deg", "los_deg"], ["delta_ep_in", "delta_ap_in"], \
    ["pipper_deg", "pipper_rate_deg_s"]


@pytest.fixture(scope="module")
def f14_log(tmp_path_factory):
    """The crossover pilot flying the F-14 task for 3 s (its run-in shortened so that it scores), 6 replicas."""
    task = load_task(TASK, overrides={"task.run_in_s": 1.0})
    out = runner.run(task, task.make_pilot("crossover"), n_replicas=N_REPLICAS, seed=SEED, duration_s=DURATION_S,
                     log_path=tmp_path_factory.mktemp("f14") / "f14.mcap")
    return out.log_path


@pytest.fixture(scope="module")
def a4(tmp_path_factory):
    """The JSBSim A-4 pursuit, hands off, for 1 s: 3 replicas logged with their poses, the first 2 also streamed
    live to an .rrd (every 7 ticks: the last batch is what `close` sends). (log, live .rrd, log as read)."""
    task = load_task(A4)
    vehicle = task.make_vehicle()
    loop = Loop(vehicle, task.make_disturbance(), NullPilot(task.controls, task.dt_s), task.signals, task.dt_s)
    folder = tmp_path_factory.mktemp("a4")
    log = McapLog(folder / "a4.mcap", poses=vehicle.poses,
                  metadata=lambda: runner.run_metadata(task, loop, 0, 3, 1.0))
    live = RerunLive(task.path.stem, loop.pilot.name, 0, scores=task.scores, controls=task.controls,
                     disturbance=tuple(s.name for s in task.signals.disturbance), poses=vehicle.poses,
                     hud=task.hud, replicas=2, every_ticks=7, save=folder / "live.rrd")
    try:
        result = loop.run(n_replicas=3, seed=0, duration_s=1.0, sinks=(log, live))
        path = log.finish(result.status, {})
    finally:
        live.close()
        log.close()
        loop.vehicle.close()
    return path, folder / "live.rrd", read_log(path)


def save(log: Path, rrd: Path, replicas=None, capsys=None) -> str:
    """`simpilot replay LOG --save RRD`: its one line of output."""
    assert replay_command.main(argparse.Namespace(log=log, save=rrd, web=False, replicas=replicas, overwrite=False)) == 0
    return capsys.readouterr().out if capsys else ""


def entities(rrd: Path) -> dict[str, pa.Table]:
    """The temporal rows of every entity of the recording, in time order."""
    batches = defaultdict(list)
    for chunk in RrdReader(rrd).stream().filter(is_static=False).to_chunks():
        batches[chunk.entity_path].append(chunk.to_record_batch())
    return {path: pa.Table.from_batches(b).sort_by("sim_time") for path, b in batches.items()}


def static(rrd: Path) -> dict[str, set[str]]:
    """Entity -> the components logged static on it."""
    out = defaultdict(set)
    for chunk in RrdReader(rrd).stream().filter(is_static=True).to_chunks():
        out[chunk.entity_path] |= set(chunk.to_record_batch().schema.names) - {"rerun.controls.RowId"}
    return out


def values(table: pa.Table, component: str, width: int) -> np.ndarray:
    """(rows, width): a list-per-row component (Scalars:scalars, Points2D:positions, ...)."""
    flat = table[component].combine_chunks().flatten()
    while pa.types.is_list(flat.type) or pa.types.is_fixed_size_list(flat.type):
        flat = flat.flatten()
    return flat.to_numpy().reshape(table.num_rows, width)


def times_ns(table: pa.Table) -> np.ndarray:
    return table["sim_time"].cast(pa.int64()).to_numpy()


def blueprint_values(rrd: Path, component: str) -> list:
    """Every value of a blueprint component (e.g. "TimePanelBlueprint:time_selection") in the recording's file."""
    reader = RrdReader(rrd)
    (store,) = reader.blueprints()
    return [batch[component].to_pylist()[0][0] for batch in (c.to_record_batch() for c in reader.stream(store=store).to_chunks())
            if component in batch.schema.names]


def views(rrd: Path) -> set[tuple[str, str, str]]:
    """(kind, name, origin) of every view of the recording's blueprint, as the file holds it."""
    reader = RrdReader(rrd)
    (store,) = reader.blueprints()
    out = set()
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kind, name, origin = (batch[f"ViewBlueprint:{c}"].to_pylist()[0][0]
                                  for c in ("class_identifier", "display_name", "space_origin"))
            out.add((kind, name, origin))
    return out


def recording_name(rrd: Path) -> str:
    chunks = RrdReader(rrd).stream().filter(content="/__properties").to_chunks()
    return next(c.to_record_batch()["RecordingInfo:name"].to_pylist()[0][0] for c in chunks
                if "RecordingInfo:name" in c.to_record_batch().schema.names)


def test_replay_writes_every_replica_with_the_blueprint_of_the_first_four(f14_log, tmp_path, capsys):
    rrd = tmp_path / "f14.rrd"
    out = save(f14_log, rrd, capsys=capsys)
    assert out.startswith(f"wrote {rrd} ({N_TICKS} tick(s) of {N_REPLICAS} replica(s) of {f14_log}, ")
    assert len(out.strip().splitlines()) == 1
    assert [r.application_id for r in RrdReader(rrd).recordings()] == ["simpilot"]
    assert recording_name(rrd) == f"f14_tracking / crossover / seed {SEED} / model"
    log = read_log(f14_log)
    tick_ns = np.round(log.time_s * 1e9).astype(np.int64)
    got = entities(rrd)
    assert set(got) == {f"/replica_{r}/{p}" for r in range(N_REPLICAS) for p in ("errors", "controls", "disturbance",
                                                                                 "hud/target", "hud/reticle",
                                                                                 "hud/horizon")}
    assert sum(t.num_rows for p, t in got.items() if p.endswith("/errors")) == N_TICKS * N_REPLICAS
    for r in range(N_REPLICAS):
        for panel, names in (("errors", ERRORS), ("controls", CONTROLS), ("disturbance", DISTURBANCE)):
            table = got[f"/replica_{r}/{panel}"]
            np.testing.assert_array_equal(times_ns(table), tick_ns)
            np.testing.assert_array_equal(values(table, "Scalars:scalars", len(names)),
                                          np.stack([log[n][r] for n in names], axis=1))
        # the person's HUD of the task's [hud]: the target at the line of sight, the reticle at the pipper (y down)
        target = got[f"/replica_{r}/hud/target"]
        expected = np.stack([log["lambda_deg"][r], -log["mu_deg"][r]], axis=1) * MIL_PER_DEG
        np.testing.assert_allclose(values(target, "Points2D:positions", 2), expected, rtol=1e-6, atol=1e-6)  # float32
        reticle = values(got[f"/replica_{r}/hud/reticle"], "Transform3D:translation", 3)
        np.testing.assert_allclose(reticle[:, 1], -log["pipper_deg"][r] * MIL_PER_DEG, rtol=1e-6, atol=1e-6)
        assert np.all(reticle[:, [0, 2]] == 0)
        # the horizon as the person's HUD draws it: through the point pitch below the boresight, tilted by bank
        # (the F-14's perturbations plus its -70.53 deg trim), y down
        strips = values(got[f"/replica_{r}/hud/horizon"], "LineStrips2D:strips", 4).reshape(-1, 2, 2)
        bank = np.radians(log["phi_deg"][r] - 70.53)
        mid, direction = strips.mean(axis=1), strips[:, 1] - strips[:, 0]
        np.testing.assert_allclose(np.arctan2(-direction[:, 1], direction[:, 0]), bank, atol=1e-5)
        down = np.stack([np.sin(bank), np.cos(bank)], axis=1)
        np.testing.assert_allclose(np.sum(mid * down, axis=1), log["theta_deg"][r] * MIL_PER_DEG, rtol=1e-5, atol=1e-3)
    statics = static(rrd)
    assert {"LineStrips2D:strips"} <= statics["/replica_0/hud/reticle"]
    assert "SeriesLines:names" in statics["/replica_0/errors"] and "/pursuit" not in statics
    shown = {(kind, name) for kind, name, _ in views(rrd)}
    assert shown == {(k, f"replica {r}: {p}") for r in range(4) for k, p in (
        ("TimeSeries", "errors"), ("TimeSeries", "controls"), ("TimeSeries", "disturbance"), ("2D", "HUD (mil)"))} | {
        ("TextDocument", "scores beside the prediction")}


def test_chosen_replicas_are_sent_and_shown(f14_log, tmp_path):
    rrd = tmp_path / "chosen.rrd"
    save(f14_log, rrd, slice(1, 6))
    got = entities(rrd)
    assert {p.split("/")[1] for p in got} == {f"replica_{r}" for r in range(1, 6)}
    assert sum(t.num_rows for p, t in got.items() if p.endswith("/controls")) == N_TICKS * 5
    assert {origin for _, _, origin in views(rrd) if origin != "/"} == {
        f"/replica_{r}/{p}" for r in range(1, 6) for p in ("errors", "controls", "disturbance", "hud")} | {"/run/scores"}
    with pytest.raises(SimpilotError, match=r"replicas 6:8 selects none of the logged replicas 0\.\.5"):
        Replay(f14_log, slice(6, 8))


def test_the_stream_reader_gives_the_log_block_by_block(f14_log, monkeypatch):
    whole = read_log(f14_log)
    log = stream_log(f14_log, slice(2, None))
    assert log.metadata == whole.metadata and log.metadata["status"] == "completed"
    assert log.names == tuple(whole.signals) and log.n_ticks == N_TICKS and log.frames == ()
    np.testing.assert_array_equal(log.replicas, [2, 3, 4, 5])
    blocks = list(log.blocks(("los_deg", "pipper_deg"), block_ticks=64))
    assert [b.time_s.size for b in blocks] == [64] * 4 + [44]
    np.testing.assert_array_equal(np.concatenate([b.time_s for b in blocks]), whole.time_s)
    for name in ("los_deg", "pipper_deg"):
        np.testing.assert_array_equal(np.concatenate([b.signals[name] for b in blocks], axis=1), whole[name][2:])
    assert all(set(b.signals) == {"los_deg", "pipper_deg"} and not b.poses for b in blocks)
    # by default a block holds about STREAM_BLOCK_BYTES of the values kept; decoding is done in pieces
    monkeypatch.setattr(mcap_log, "STREAM_BLOCK_BYTES", 100 * 8 * 2 * 4)
    monkeypatch.setattr(mcap_log, "STREAM_DECODE_BYTES", 1)
    blocks = list(log.blocks(("los_deg", "pipper_deg")))
    assert [b.time_s.size for b in blocks] == [100, 100, 100]
    np.testing.assert_array_equal(np.concatenate([b.signals["los_deg"] for b in blocks], axis=1), whole["los_deg"][2:])
    with pytest.raises(SimpilotError, match="the log has no signal 'nonsense'"):
        log.blocks(("nonsense",))


def no_rrd_left(folder: Path, log: Path) -> bool:
    return sorted(folder.iterdir()) == [log]


def test_a_cut_log_is_one_error_naming_it_before_anything_is_written(f14_log, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(f14_log.read_bytes()[: f14_log.stat().st_size // 2])
    with pytest.raises(LogReadError, match=rf"^{cut}: not a finalised MCAP log \(.+\); a killed run's NAME.partial "
                                           r"is finalised by `simpilot recover NAME.partial`$"):
        save(cut, tmp_path / "cut.rrd")
    assert no_rrd_left(tmp_path, cut)
    text = tmp_path / "text.mcap"
    text.write_text("not a log")
    with pytest.raises(LogReadError, match=rf"^{text}: not an MCAP log \(no MCAP magic\)$"):
        Replay(text)


def test_a_damaged_chunk_is_one_error_and_leaves_no_half_written_rrd(f14_log, tmp_path):
    data = bytearray(f14_log.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)  # inside a chunk: its CRC or its compression fails
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    rrd = tmp_path / "damaged.rrd"
    with pytest.raises(LogReadError, match=rf"^{damaged}: damaged after t = \d+\.\d\d s \(.+\)$"):
        save(damaged, rrd)
    assert no_rrd_left(tmp_path, damaged)


def test_bad_requests_are_one_error(f14_log, tmp_path):
    for rrd, message in ((tmp_path / "out.txt", "a Rerun recording's name ends in .rrd"),
                         (tmp_path / "no" / "out.rrd", "no such folder"),
                         (tmp_path / "missing.mcap", "no such file")):
        with pytest.raises(SimpilotError, match=message):
            save(tmp_path / "missing.mcap" if message == "no such file" else f14_log, rrd)
    with pytest.raises(SimpilotError, match="--save and --web conflict"):
        replay_command.main(argparse.Namespace(log=f14_log, save=tmp_path / "x.rrd", web=True, replicas=None))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening_addresses(port: int) -> set[str]:
    """The local addresses a TCP port listens on (from /proc/net/tcp: state 0A)."""
    found = set()
    with open("/proc/net/tcp") as table:
        for row in table.read().splitlines()[1:]:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                found.add(socket.inet_ntoa(bytes.fromhex(address)[::-1]))
    return found


def test_web_serves_the_viewer_connected_to_the_replay_on_this_machine_only(f14_log):
    replay = Replay(f14_log, slice(0, 1))
    grpc_port, web_port = free_port(), free_port()
    try:
        url = replay.serve(grpc_port=grpc_port, web_port=web_port)
        assert url == f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=10) as page:
            assert page.status == 200 and b"Rerun" in page.read()
        assert listening_addresses(web_port) == listening_addresses(grpc_port) == {"127.0.0.1"}
    finally:
        replay.close()
    assert replay.server.returncode is not None
    # the server's binary (a child of `python -m rerun`) is stopped with it: nothing listens on its ports any more
    assert listening_addresses(web_port) == listening_addresses(grpc_port) == set()


def test_web_on_a_taken_port_is_one_error(f14_log):
    replay = Replay(f14_log, slice(0, 1))
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        with pytest.raises(SimpilotError, match="did not start on 127.0.0.1"):
            replay.serve(grpc_port=taken.getsockname()[1], web_port=free_port())
    assert replay.server.poll() is not None


def pose_rows(log, replica: int, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """The translation and quaternion the log's signals give a frame of a replica."""
    names = [f"{frame}_{n}" for n in ("north_ft", "east_ft", "down_ft", "roll_deg", "pitch_deg", "yaw_deg")]
    return z_up(np.stack([log[n][replica] for n in names], axis=1))


def test_a_log_with_poses_replays_the_pursuit_in_3d(a4, tmp_path):
    path, _, log = a4
    rrd = tmp_path / "a4.rrd"
    save(path, rrd)
    got = entities(rrd)
    frames = {f"/pursuit/replica_{r}/{f}" for r in range(3) for f in ("pursuer", "target")}
    assert frames <= set(got)
    for r in range(3):
        for frame in ("pursuer", "target"):
            table = got[f"/pursuit/replica_{r}/{frame}"]
            assert table.num_rows == 100
            np.testing.assert_array_equal(times_ns(table), np.round(log.time_s * 1e9).astype(np.int64))
            translation, quaternion = pose_rows(log, r, frame)
            np.testing.assert_allclose(values(table, "Transform3D:translation", 3), translation, rtol=1e-6)
            np.testing.assert_allclose(values(table, "Transform3D:quaternion", 4), quaternion, atol=1e-6)
        for frame in ("pursuer", "target"):  # each aircraft's trail: its positions, shown over the last TRAIL_S
            trail = got[f"/pursuit/trails/replica_{r}/{frame}"]
            np.testing.assert_allclose(values(trail, "Points3D:positions", 3), pose_rows(log, r, frame)[0], rtol=1e-6)
    statics = static(rrd)
    assert all("Boxes3D:half_sizes" in statics[f] for f in frames)
    assert ("3D", "pursuit (ft): following replica_0/pursuer", "/pursuit") in views(rrd)
    assert blueprint_values(rrd, "EyeControls3D:tracking_entity") == ["/pursuit/replica_0/pursuer"]  # the chase camera
    (ranges,) = blueprint_values(rrd, "VisibleTimeRanges:ranges")
    assert ranges["timeline"] == "sim_time" and ranges["range"]["start"] == -20_000_000_000
    assert blueprint_values(rrd, "TimePanelBlueprint:time_selection") == []  # 1 s of a 20 s run-in: no window


def test_the_live_sink_streams_what_a_replay_of_the_log_shows(a4, tmp_path):
    path, live_rrd, _ = a4
    replayed = tmp_path / "a4-first-two.rrd"
    save(path, replayed, slice(0, 2))
    live, logged = entities(live_rrd), entities(replayed)
    assert set(live) == set(logged) and len(live) == 2 * 6 + 2 * 2 * 2  # panels, HUD with horizon, frames, trails
    for entity, table in logged.items():
        assert live[entity].num_rows == table.num_rows == 100, entity
        for column in table.schema.names:
            if column != "rerun.controls.RowId":
                assert live[entity][column].to_pylist() == table[column].to_pylist(), (entity, column)
    assert views(live_rrd) == views(replayed) - {("TextDocument", "scores beside the prediction", "/run/scores")}
    assert recording_name(live_rrd) == "a4_windup_turn / none / seed 0 / model"


def test_the_live_sink_reads_only_what_it_draws():
    live = RerunLive("f14_tracking", "ocm", 3, scores=ERRORS + CONTROLS, controls=CONTROLS, disturbance=DISTURBANCE,
                     save=Path("unused.rrd"))
    assert live.signals == tuple(ERRORS + CONTROLS + DISTURBANCE) and live.name == "f14_tracking / ocm / seed 3 / model"
    for kw, message in ((dict(replicas=5), "1 to 4 replicas, not 5"), (dict(every_ticks=0), "every N >= 1 ticks"),
                        (dict(url="rerun+http://127.0.0.1:9876/proxy", save=Path("x.rrd")), "not both")):
        with pytest.raises(SimulationError, match=message):
            RerunLive("t", "p", 0, scores=ERRORS, controls=CONTROLS, disturbance=DISTURBANCE, **kw)


def test_without_a_display_the_viewer_is_one_error_and_no_log_is_left(tmp_path, monkeypatch, capsys):
    from simpilot.cli import main

    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    log = tmp_path / "live.mcap"
    assert main(["run", str(TASK), "--rerun", "--duration", "0.2", "--log", str(log)]) == 2
    assert capsys.readouterr().err == ("simpilot: error: live view: no display for the Rerun viewer "
                                       "(neither DISPLAY nor WAYLAND_DISPLAY is set)\n")
    assert list(tmp_path.iterdir()) == []


def test_the_time_panel_selects_the_scoring_window_and_a_text_sets_the_scores_beside_the_prediction(tmp_path, capsys):
    """A run past its run-in: the replay's time panel selects the scoring window, from the run-in to the end, and its
    text panel gives the run's RMS scores over that window (those `run` printed) beside its pilot's prediction."""
    from simpilot.cli import main as main_cli

    log = tmp_path / "lab.mcap"
    assert main_cli(["run", str(SMALL), "--duration", "6", "--replicas", "3", "--log", str(log)]) == 0
    printed = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()
               if line.startswith("  ") and "[" in line}
    rrd = Replay(log).save(tmp_path / "lab.rrd")
    assert blueprint_values(rrd, "TimePanelBlueprint:time_selection") == [{"min": 5_000_000_000, "max": 6_000_000_000}]
    (chunk,) = [c for c in RrdReader(rrd).stream().filter(is_static=True).to_chunks() if c.entity_path == "/run/scores"]
    text = chunk.to_record_batch()["TextDocument:text"].to_pylist()[0][0]
    task = load_task(SMALL)
    predicted = task.make_pilot("crossover").predict(task.plant)
    for name in ("error_deg", "u"):
        row = next(line for line in text.splitlines() if line.startswith(f"| {name} |"))
        assert row.split("|")[2].split()[0] == f"{float(printed[name]):.4g}" and f"{predicted.rms(name):.4g}" in row


def test_the_predictor_symbol_replays_where_the_predictive_display_put_it(tmp_path):
    log = tmp_path / "predictor.mcap"
    from simpilot.cli import main as main_cli

    assert main_cli(["run", str(SMALL), "--variant", "predictor", "--duration", "1", "--log", str(log)]) == 0
    rrd = Replay(log).save(tmp_path / "predictor.rrd")
    shown = values(entities(rrd)["/replica_0/hud/predictor"], "Points2D:positions", 2)
    np.testing.assert_allclose(shown[:, 1], -read_log(log)["error_predicted_deg"][0] * MIL_PER_DEG, rtol=1e-5, atol=1e-5)
    assert np.all(shown[:, 0] == 0)


def test_run_rerun_saves_the_live_view_to_a_file_or_refuses_a_bad_target(tmp_path, capsys):
    from simpilot.cli import main as main_cli

    rrd = tmp_path / "live.rrd"
    assert main_cli(["run", str(SMALL), "--rerun", str(rrd), "--duration", "1", "--no-log"]) == 0
    assert set(entities(rrd)) >= {"/replica_0/errors", "/replica_0/controls"}
    assert main_cli(["run", str(SMALL), "--rerun", "somewhere", "--duration", "1", "--no-log"]) == 2
    assert "--rerun somewhere: a file OUT.rrd or an address" in capsys.readouterr().err
