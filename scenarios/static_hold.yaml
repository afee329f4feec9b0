# CoGiRo holding its home pose "0" (Fig. 5: the centre of the workspace, 1 m up) for a few
# seconds, without payload: the simplest closed loop, a check of gravity compensation and of
# the static tension distribution. The other fields (friction truth, the three controllers and
# their nominal models) are the paper scenario's defaults (scenario.py).
robot:
  name: cogiro                # CoGiRo's measured data sheet (cdpr_drake/data/cogiro.yaml)
payload:
  mass: 0.0                   # kg: nothing carried
trajectory:                   # two equal waypoints: a rest
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 3.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
controller: feedforward       # the one `cdpr-drake simulate` runs; `compare` runs them all
tension_method: polygon
duration: 3.0                 # s
