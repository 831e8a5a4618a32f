"""
Helpers shared by the tests in ``tests/`` and ``src/*/test/``.

Imported as ``support.<module>``; the root ``conftest.py`` puts ``tests/`` on the import path.

* :mod:`support.cli`: run a command-line tool in-process or as a real process, check its one-line error;
* :mod:`support.bad_inputs`: the bad-input corpus' case tables and the builders of its large, binary and
  bag inputs (the small files are in ``tests/bad_inputs/``, reached through the ``bad_inputs`` fixture);
* :mod:`support.road_bags`: the one writer of valid synthetic road bags (through the production
  ``aux_common.road_bag.write_road_bag``);
* :mod:`support.msgfill`: ROS messages with a distinct value in every field;
* :mod:`support.graph_harness`: the graph's processes started one by one (kill, stop, restart).
* :mod:`support.bench_scripts`: the scripts under ``bench/`` loaded as modules.
"""
