"""Running the whole graph: bag player, recorder, graph runner, report, launch files."""
