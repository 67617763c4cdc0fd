"""The live web dashboard of the twin: settings, the page's data model, the web server and the static page.

No ROS here: ``drill_twin.ros.dashboard_node`` feeds the model from the topics and hands commands back. The browser
side (``static/``) needs no network and no build step; uPlot is vendored with its licence (``static/vendor``).
"""
