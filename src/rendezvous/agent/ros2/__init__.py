"""ROS 2 transport: one OS process per robot (an rclpy node) and a world node.

Imports ``rclpy`` only inside functions: the core package never needs it (extra ``ros``).
Topics, types and QoS: :mod:`rendezvous.agent.ros2.common`.
"""
