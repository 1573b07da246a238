"""A run's log in Rerun: read block by block (`stream_log`), each block sent as columns, so that a replay's
memory is bounded by a block whatever the log's size. Written to an .rrd (`save`), served to the web viewer
(`serve`) or sent to a spawned native viewer (`spawn`).

The panels come from the log's metadata: the errors are the task's scored signals that are not controls
(``[scores] signals``), the controls the task's ``[controls] names`` (both as the run's variant or overrides
set them), the disturbance the outputs of its disturbance filter file. Every selected replica is sent; the
blueprint shows the first SHOWN_ROWS of them unless replicas were chosen."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
import uuid
from dataclasses import replace
from pathlib import Path
from urllib.parse import quote

import numpy as np

from ..cockpit.hud_spec import read_hud
from ..config import Section
from ..errors import ConfigError, SimpilotError
from ..measurement import rebuilt_task
from ..sinks.mcap_log import LogStream, stream_log
from ..statistics import mean_ci
from .blueprint import SHOWN_ROWS, blueprint
from .scene import SCORES_PATH, Panels, Scene, new_recording, reach, recording_name, spawn_viewer

GRPC_PORT, WEB_PORT = 9876, 9090
#: where the web server listens unless asked otherwise: this machine only
LOCAL = "127.0.0.1"
#: how long the web server may take to listen
SERVER_START_S = 30.0
#: how long one block may take to reach its viewer or file
BLOCK_TIMEOUT_S = 600.0


def _listening(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def log_panels(log: LogStream) -> Panels:
    """The panels of a log, from the task and disturbance-filter files its metadata holds."""
    meta = log.metadata
    try:
        task = tomllib.loads(meta["task_toml"])
        overrides = json.loads(meta.get("task_overrides", "{}"))
        outputs = tomllib.loads(meta["disturbance_filter_toml"]).get("outputs", [])
        scores = overrides.get("scores.signals", task.get("scores", {}).get("signals", []))
        controls = overrides.get("controls.names", task.get("controls", {}).get("names", []))
        disturbance = [o["name"] for o in outputs]
    except (KeyError, TypeError, ValueError) as exc:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        raise SimpilotError(f"{log.path}: its metadata does not describe a simpilot task ({type(exc).__name__}: {exc})") from None
    variant = task.get("variants", {}).get(meta.get("task_variant") or "", {}).get("set", {})
    table = dict(task.get("hud", {})) | {k.removeprefix("hud."): v for k, v in {**variant, **overrides}.items()
                                          if k.startswith("hud.")}
    try:  # the HUD as the task drew it for a person (the run's variant and overrides set)
        hud = read_hud(Section(table, f"{log.path}: the logged task's [hud]", Path(".")))
    except ConfigError as exc:
        raise SimpilotError(str(exc)) from None
    panels = Panels.of(scores, controls, disturbance, log.names, log.frames, hud)
    return replace(panels, series=log.series_topics, scores=tuple(s for s in scores if s in panels.signals))


def scores_text(log: LogStream, window_s: tuple[float, float], sums: dict[str, np.ndarray], n: int) -> str:
    """The run's RMS scores over the scoring window (`sums`: each score's sum of squares per replica over its `n`
    ticks) beside its pilot's prediction for the task rebuilt from the log (a person's run: the OCM's), as
    markdown."""
    meta = log.metadata
    pilot = meta.get("pilot", "?")
    model = "ocm" if pilot == "person" else pilot
    try:
        with rebuilt_task(meta, log.path) as task:
            designed = task.make_pilot(model) if model != "none" else None
            prediction = designed.predict(task.plant) if designed is not None else None
        why = "" if prediction is not None else f"the {model} pilot predicts nothing"
    except SimpilotError as exc:
        prediction, why = None, str(exc)
    lines = [f"**{meta.get('task_path', '?')}**, flown by {pilot} ({meta.get('operator', '?')}), seed "
             f"{meta.get('seed', '?')}", "",
             f"| score | RMS over {window_s[0]:.1f}-{window_s[1]:.1f} s, {log.replicas.size} replica(s) [95% CI] | "
             f"{model} predicted |", "|---|---|---|"]
    for name, total in sums.items():
        est = mean_ci(np.sqrt(total / n))
        ci = "" if est.n < 2 else f" [{est.interval()[0]:.4g}, {est.interval()[1]:.4g}]"
        predicted = prediction.rms(name) if prediction is not None else None
        lines.append(f"| {name} | {est.mean:.4g}{ci} | {'' if predicted is None else f'{predicted:.4g}'} |")
    if why:
        lines += ["", f"no prediction: {why}"]
    return "\n".join(lines)


def log_name(log: LogStream) -> str:
    meta = log.metadata
    return recording_name(Path(meta.get("task_path", "task")).stem, meta.get("pilot", "?"), meta.get("seed", "?"),
                          meta.get("task_variant") or None, meta.get("operator", "?"))


class Replay:
    """A log opened for replay (its summary read, no message yet): its panels, its blueprint and a recording
    of its own, which `save`, `serve` or `spawn` sends. `replicas` are the run's replica numbers (default:
    every logged one)."""

    def __init__(self, log: Path, replicas: slice | None = None):
        self.log = Path(log)
        self.stream = stream_log(self.log, replicas)
        self.panels = log_panels(self.stream)
        ids = self.stream.replicas.tolist()
        meta = self.stream.metadata
        window = (float(meta["run_in_s"]), float(meta["duration_s"])) if {"run_in_s", "duration_s"} <= set(meta) else None
        self.window_s = window  # the scoring window
        self.blueprint = blueprint(self.panels, ids if replicas is not None else ids[:SHOWN_ROWS], window)
        self.recording = new_recording(log_name(self.stream))

    def _send(self, viewer: str) -> None:
        """Every block as columns, each flushed to `viewer` before the next is read: what is queued stays
        one block."""
        scene = Scene(self.recording, self.panels)
        ids = self.stream.replicas.tolist()
        scene.send_static(ids)
        sums, n = {name: np.zeros(len(ids)) for name in self.panels.scores}, 0
        start = self.window_s[0] if self.window_s is not None else np.inf
        for block in self.stream.blocks(self.panels.signals):
            scene.send(block.time_s, ids, block.signals, block.poses)
            reach(self.recording, viewer, BLOCK_TIMEOUT_S)
            scored = block.time_s >= start - 1e-9  # the score accumulator's ticks: from the run-in on
            n += int(scored.sum())
            for name in sums:
                sums[name] += np.sum(block.signals[name][:, scored] ** 2, axis=1)
        if self.panels.scores:
            scene.send_text(SCORES_PATH, scores_text(self.stream, self.window_s, sums, n) if n else
                            "no scores: the run ended before its scoring window")
        for topic in self.panels.series:
            scene.send_series(topic, self.stream.series(topic))
            reach(self.recording, viewer, BLOCK_TIMEOUT_S)

    def save(self, rrd: Path, overwrite: bool = False) -> Path:
        """Write the replay to `rrd` (an existing file only with `overwrite`): under a temporary name in the same
        folder, renamed once complete, so that a failure leaves no half-written file."""
        rrd = Path(rrd)
        if rrd.suffix != ".rrd":
            raise SimpilotError(f"{rrd}: a Rerun recording's name ends in .rrd")
        if rrd.is_dir() or not rrd.parent.is_dir():
            raise SimpilotError(f"{rrd}: {'a folder' if rrd.is_dir() else f'no such folder {rrd.parent}'}")
        if rrd.resolve() == self.log.resolve():
            raise SimpilotError(f"{rrd}: the log itself; write the recording to another name")
        if rrd.exists() and not overwrite:
            raise SimpilotError(f"{rrd} exists (--overwrite replaces it)")
        scratch = rrd.with_name(f".{rrd.name}.{uuid.uuid4().hex[:8]}.partial")
        try:  # the folder must take a file before Rerun is handed it
            os.close(os.open(scratch, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        except OSError as exc:
            raise SimpilotError(f"{rrd}: cannot write in {rrd.parent} ({exc.strerror or exc})") from None
        try:
            self.recording.save(scratch, default_blueprint=self.blueprint)
            self._send(str(scratch))
            self.recording.disconnect()  # the file closed, its footer written
            os.replace(scratch, rrd)
        except BaseException:
            self.recording.disconnect()
            scratch.unlink(missing_ok=True)
            raise
        return rrd

    def serve(self, bind: str = LOCAL, grpc_port: int = GRPC_PORT, web_port: int = WEB_PORT) -> str:
        """Serve the replay to the web viewer: Rerun's own server (``rerun --serve-web``, a child process that
        keeps the recording, the oldest dropped beyond 1 GiB, and hosts the viewer) listening on `bind` only
        (default this machine: `LOCAL`), sent every block; returns the web viewer's address. `close` stops it."""
        command = [sys.executable, "-m", "rerun", "--serve-web", "--bind", bind, "--web-viewer-port", str(web_port),
                   "--port", str(grpc_port), "--server-memory-limit", "1GiB"]
        self._errors = tempfile.TemporaryFile(mode="w+")
        self.server = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                       stderr=self._errors, start_new_session=True)
        host = "localhost" if bind in ("0.0.0.0", "::") else bind
        deadline = time.monotonic() + SERVER_START_S
        while not all(_listening(host, port) for port in (grpc_port, web_port)):
            if self.server.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise SimpilotError(f"the Rerun web server did not start on {bind} ports {grpc_port}, {web_port} "
                                    f"(is a port taken?): {self._said()}")
            time.sleep(0.05)
        uri = f"rerun+http://{host}:{grpc_port}/proxy"
        self.recording.connect_grpc(uri, default_blueprint=self.blueprint)
        self._send(f"the Rerun server at {uri}")
        return f"http://{host}:{web_port}/?url={quote(uri, safe='')}"

    def _said(self) -> str:
        self._errors.seek(0)
        lines = [line.strip() for line in self._errors.read().splitlines() if line.strip()]
        return lines[-1] if lines else "it said nothing"

    def close(self) -> None:
        """Stop the web server `serve` started (if any): its whole session, since `python -m rerun` runs the server's
        binary as a child that would otherwise outlive it and keep the ports."""
        server = getattr(self, "server", None)
        if server is None:
            return
        if server.poll() is None:
            self.recording.disconnect()
        try:
            os.killpg(server.pid, signal.SIGTERM)  # the session `serve` started it in
        except ProcessLookupError:
            return
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(server.pid, signal.SIGKILL)
            server.wait()

    def spawn(self) -> None:
        """Send the replay to a native Rerun viewer started for it."""
        try:
            spawn_viewer(self.recording, self.blueprint)
        except SimpilotError as exc:
            raise SimpilotError(f"{exc}; write a file with --save out.rrd, or serve --web") from None
        self._send("the spawned Rerun viewer")
        self.recording.disconnect()
