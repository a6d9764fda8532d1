"""The twin's topics and their message types: now in :mod:`pneu_control.contract`."""
from __future__ import annotations

from pneu_control.contract import (  # noqa: F401  (re-exported until the importers move)
    CLOCK_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC, STATE_A_TOPIC,
    STATE_B_TOPIC, TOPICS_BY_NAME, TWIN_TOPICS, VALVE_A_TOPIC, VALVE_B_TOPIC, TwinTopic)
