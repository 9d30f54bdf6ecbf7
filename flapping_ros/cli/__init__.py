"""The ``flapping-ros`` command: the dispatcher, one module per subcommand, shared options.

ROS modules are imported lazily, only by the subcommands that run a node.
"""
