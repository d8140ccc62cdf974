"""The harness that runs whole node graphs for the demo, the benchmarks and the tests.

ROS-side like ``nodes/``, but no node imports it: a watcher node that observes the graph
(``graph_watcher``), a DDS domain of one's own (``domain``) and the processes of a graph
run (``graph_run``).
"""
