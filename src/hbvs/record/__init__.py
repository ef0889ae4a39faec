"""What a run leaves behind: its run folder, log, summary and figures, and the recorders that
observe its steps (ROS 2 bags, Rerun files, saved frames), with the run driver that sets them
up around the loop and tears them down however the run ends.
"""
