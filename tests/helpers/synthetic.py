"""Synthetic recordings of the twin, written with :class:`pneu_twin.bag.writer.BagWriter` (no ROS).

A test fixture (also used by ``benchmarks/bench_analyse.py``): a run whose answer is known.  Each cylinder follows
its setpoint (90 % of a move to A, 10 % to B, as the splitter splits it) as a
first-order lag, so every step settles at ``-tau ln(band)`` after it is commanded.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pneu_control.contract import (SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC,
                                   STATE_A_TOPIC, STATE_B_TOPIC)
from pneu_twin.bag import cdr
from pneu_twin.bag.recording_info import TopicLoss
from pneu_twin.bag.schemas import OfferedQos
from pneu_twin.bag.writer import BagWriter

SHARE_A = 0.9
STATE_QOS = OfferedQos(depth=10)
LATCHED_QOS = OfferedQos(depth=1, durability='transient_local')


@dataclass(frozen=True)
class SyntheticRun:
    """What was written: enough to know the right answers.

    :param steps: (t [s], total setpoint X [m]) of each setpoint message.
    :param tau_s: time constant of both cylinders [s].
    :param messages: messages written per topic.
    """

    steps: tuple[tuple[float, float], ...]
    tau_s: float
    messages: dict[str, int]


def first_order(t_s: np.ndarray, events: Sequence[tuple[float, float]], tau_s: float,
                x0_m: float = 0.0) -> np.ndarray:
    """Response [m] of a unit-gain first-order lag to a staircase of setpoints."""
    x = np.full(len(t_s), x0_m, dtype=np.float64)
    start = x0_m
    for k, (t_event, target) in enumerate(events):
        t_next = events[k + 1][0] if k + 1 < len(events) else np.inf
        inside = (t_s >= t_event) & (t_s < t_next)
        x[inside] = target + (start - target) * np.exp(-(t_s[inside] - t_event) / tau_s)
        start = target + (start - target) * np.exp(-(t_next - t_event) / tau_s) \
            if np.isfinite(t_next) else target
    return x


def write_synthetic_run(path: str | os.PathLike[str], *, duration_s: float,
                        rate_hz: float = 1000.0,
                        steps: Sequence[tuple[float, float]] = ((1.0, 0.1),),
                        tau_s: float = 0.1, compression: str = 'zstd',
                        chunk_size_bytes: int = 1024 * 1024, overwrite: bool = False,
                        batch_s: float = 10.0,
                        unrecorded_totals: Sequence[int] = (), run_id: str = '') -> SyntheticRun:
    """Write a run of both cylinders following ``steps`` of the total setpoint.

    States are written in batches of ``batch_s`` so memory stays flat for long runs;
    ``log_time`` = ``header.stamp`` (a lossless recorder on the plant's clock).

    :param path: the ``.mcap`` file to create.
    :param duration_s: length of the run [s].
    :param rate_hz: state rate per cylinder [Hz].
    :param steps: (time [s], total setpoint X [m]) of each setpoint message.
    :param tau_s: first-order time constant of both cylinders [s].
    :param run_id: ``header.frame_id`` of the states (the plant's run id).
    :param unrecorded_totals: indices into ``steps`` whose ``/pneu/setpoint`` sample is
        left out (only the splitter's answers are written, as when the client left
        before the recorder matched it).
    """
    events_a = [(t, SHARE_A * x) for t, x in steps]
    events_b = [(t, (1.0 - SHARE_A) * x) for t, x in steps]
    with BagWriter(path, compression=compression, chunk_size_bytes=chunk_size_bytes,
                   overwrite=overwrite) as writer:
        for topic in (SETPOINT_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC):
            writer.add_topic(topic, offered_qos=[LATCHED_QOS])
        for topic in (STATE_A_TOPIC, STATE_B_TOPIC):
            writer.add_topic(topic, offered_qos=[STATE_QOS])
        pending = sorted((t, x, k in unrecorded_totals) for k, (t, x) in enumerate(steps))
        n_samples = int(round(duration_s * rate_hz))
        per_batch = max(1, int(round(batch_s * rate_hz)))
        for first in range(0, n_samples, per_batch):
            index = np.arange(first, min(first + per_batch, n_samples))
            stamps = np.round(index * (1e9 / rate_hz)).astype(np.int64)
            t = stamps / 1e9
            encoded = {}
            for topic, events in ((STATE_A_TOPIC, events_a), (STATE_B_TOPIC, events_b)):
                x = first_order(t, events, tau_s)
                v = np.gradient(x, t) if len(t) > 1 else np.zeros_like(x)
                encoded[topic] = cdr.encode_columns(cdr.CYLINDER_STATE, {
                    'stamp_ns': stamps, 'position': x, 'velocity': v,
                    'pressure_cap': 3e5 + 2e5 * np.tanh(v * 10.0),
                    'pressure_rod': 3e5 - 2e5 * np.tanh(v * 10.0)}, frame_id=run_id)
            for i, stamp in enumerate(stamps.tolist()):
                while pending and pending[0][0] * 1e9 <= stamp:
                    _write_setpoints(writer, pending.pop(0))
                writer.write(STATE_A_TOPIC, encoded[STATE_A_TOPIC][i], stamp)
                writer.write(STATE_B_TOPIC, encoded[STATE_B_TOPIC][i], stamp)
        while pending:
            _write_setpoints(writer, pending.pop(0))
        # Written whole: a lossless recording says so, as the recorder would.
        counts = writer.close({topic: TopicLoss(n, 0, 'synthetic: every message written')
                               for topic, n in writer.counts.items()})
    return SyntheticRun(tuple(steps), tau_s, counts)


def _write_setpoints(writer: BagWriter, step: tuple[float, float, bool]) -> None:
    t_s, x_m, unrecorded = step
    stamp = int(round(t_s * 1e9))
    for topic, value in ((SETPOINT_TOPIC, x_m), (SETPOINT_A_TOPIC, SHARE_A * x_m),
                         (SETPOINT_B_TOPIC, (1.0 - SHARE_A) * x_m)):
        if topic == SETPOINT_TOPIC and unrecorded:
            continue
        writer.write(topic, cdr.encode_message(cdr.SETPOINT, {
            'header.stamp.sec': stamp // 1_000_000_000,
            'header.stamp.nanosec': stamp % 1_000_000_000, 'position': value}), stamp)
