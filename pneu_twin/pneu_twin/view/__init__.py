"""The live view's ROS-free core: what the Foxglove bridge (``pneu_twin.view_node``) relays.

- :mod:`.channels`: the channel table (every twin topic as a ``ros2msg``/``cdr``
  channel, plus the derived channel of the total position X and the setpoint);
- :mod:`.derived`: the derived sample (X = x_a + x_b at one plant instant, the
  applied total setpoint);
- :mod:`.client_setpoint`: a setpoint published by a Foxglove client, decoded and
  validated as every setpoint is (:meth:`pneu_control.logic.SetpointSplitter.check`);
- :mod:`.layout`: the topics and fields a Foxglove layout file uses.

Nothing here imports rclpy or the Foxglove SDK: the node unpacks, calls these, logs.
"""
