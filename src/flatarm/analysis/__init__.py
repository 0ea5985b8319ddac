"""Studies of scenarios: one evaluated, grids of them (resumable, on processes or Dask), the valley of the map,
minimum time, the design search, sensitivity to the spring's error, and the replay in MuJoCo."""
