"""Publishing CDR bytes without rclpy's per-call Python wrapper (the lock-step hot path).

``Publisher.publish(data)`` enters the publisher's handle, tests the argument against
the message type and against ``bytes``, then calls the handle's ``publish_raw``: about
2 us of Python per message on this machine (issue 12: 3.5 us against 1.5 us for the
call alone), four to five messages per lock-step step.  The hot paths publish bytes
they packed themselves (:mod:`pneu_control.wire`), so the tests are moot there and the
handle's ``publish_raw`` is called directly.  It is the same rcl call: the same bytes
reach the same DDS writer.  The handle's ``with`` guards only against a destruction
racing the call from another thread; the twin's nodes publish from their executor's
thread and are destroyed after leaving it (a publish after destruction raises
rclpy's ``RCLError``, "publisher pointer is invalid", rather than crashing).
"""
from __future__ import annotations

from collections.abc import Callable


def raw_publish(publisher) -> Callable[[bytes], None]:
    """The function publishing serialized bytes on ``publisher`` (an rclpy Publisher).

    Falls back to ``publisher.publish`` on an rclpy whose handle has no
    ``publish_raw`` (the same effect, the wrapper's cost).
    """
    direct = getattr(publisher.handle, 'publish_raw', None)
    return direct if callable(direct) else publisher.publish
