"""Studies over the model: calibration, uncertainty, global sensitivity (issue 10).

Plain numpy/scipy (SALib and Dask where named), no ROS import. Library defaults are safe in a
notebook: one worker, no progress bar, no matplotlib backend chosen; the CLI turns them on.
"""
