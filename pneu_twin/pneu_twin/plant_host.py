"""What the plant node offers its schedulers (:mod:`.plant_lockstep`, :mod:`.plant_realtime`).

A typing protocol, so that a scheduler names what it uses of the node without
importing the node module (which imports the schedulers).
"""
from __future__ import annotations

from typing import Any, Protocol

from pneu_twin.model.plant import Plant


class PlantHost(Protocol):
    """The plant node as its scheduler sees it.

    :ivar plant: the model core being stepped.
    :ivar period_s: control period [s]; ``period_ns`` the same in integer ns.
    :ivar final_step: the step after which the run ends, or None (until stopped).
    :ivar held: the latest valid command per axis [V] (5 V before any).
    :ivar finished: the run has ended (``done`` completed), as a plain flag.
    :ivar command_timeout_s: real time: age of a command beyond which its valve is
        centred [s] (a parameter change may update it).
    """

    plant: Plant
    period_s: float
    period_ns: int
    final_step: int | None
    held: dict[str, float]
    command_timeout_s: float
    refused_commands: int
    conflict: str | None
    done: Any
    finished: bool
    steady_clock: Any

    def publish_state(self) -> int: ...
    def valid_voltage(self, axis: str, voltage: float) -> float | None: ...
    def finish(self) -> None: ...
    def discovery_settled(self) -> bool: ...
    def start_stamps_now(self) -> None: ...
    def state_publisher(self, axis: str) -> Any: ...
    def valve_subscription(self, axis: str) -> Any: ...
    def create_timer(self, period_s: float, callback: Any, clock: Any = None) -> Any: ...
    def get_logger(self) -> Any: ...
