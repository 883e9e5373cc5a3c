"""What a person looks at: figures, Rerun recordings and rendered video.

* :mod:`~auv_env.views.plotting`: the figures' shared layer (matplotlib).
* :mod:`~auv_env.views.recording`: Rerun recordings (``run.rrd``) and live streams.
* :mod:`~auv_env.views.render`: headless frames and mp4 videos of the vehicle.

Nothing is re-exported: each module loads a heavy library of its own (matplotlib, rerun-sdk,
MuJoCo's renderer), and importing one view must not load the others.
"""
