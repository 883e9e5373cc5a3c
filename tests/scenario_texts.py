"""Scenario text that several test modules build their small scenarios from."""

#: the middle of a short scenario: the reduced plant with unlimited fins, starting at 4 m depth and
#: tracking 5 + 1.5 sin(2 pi t / 20) m; a test adds ``name`` and ``duration`` above it, the
#: controller and any further tables below it
REDUCED3_SINE_TRACKING = """\
[plant]
kind = "reduced3"

[actuators]
fin_limit = inf

[initial]
position = [0.0, 0.0, 4.0]

[reference.depth]
kind = "sine"
offset = 5.0
amplitude = 1.5
period = 20.0
"""
