"""lfd_ros.job: the main job (``lfd demo``), an orchestrator of the node graph, not a node.

:mod:`~lfd_ros.job.main_job` starts the graph as processes, records the scripted teleoperator's
demonstrations, scores, segments and learns over the graph's services, executes the learned task
for new poses through the ExecuteTask action and collects the figures for the report
(:mod:`lfd_ros.viz.job_report`).
"""
