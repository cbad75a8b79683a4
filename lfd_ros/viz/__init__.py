"""Plots of lfd_ros results (matplotlib, Agg back end, written to files)."""
