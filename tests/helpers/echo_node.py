"""Echo node for the interface round-trip test: republishes every pneu_interfaces message.

Runs in its own process: subscribes to ``/roundtrip/in/<Type>`` and publishes the
message unchanged on ``/roundtrip/out/<Type>``.
"""
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from pneu_control.spinning import spin
from pneu_interfaces.msg import CylinderState, Setpoint, ValveCommand

TYPES = (Setpoint, CylinderState, ValveCommand)


class Echo(Node):
    def __init__(self) -> None:
        super().__init__('roundtrip_echo')
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._keep = []
        for msg_type in TYPES:
            name = msg_type.__name__
            pub = self.create_publisher(msg_type, f'/roundtrip/out/{name}', qos)
            self._keep.append(self.create_subscription(
                msg_type, f'/roundtrip/in/{name}', pub.publish, qos))


def main() -> None:
    rclpy.init()
    node = Echo()
    print('ready', flush=True)
    try:
        spin(node)   # the project's spin_once loop: sees SIGINT/SIGTERM promptly
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
