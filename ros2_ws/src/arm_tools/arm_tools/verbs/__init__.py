"""``armctl`` verbs of the runtime: run, topic, service, node, bag (ros2's argument order)."""
