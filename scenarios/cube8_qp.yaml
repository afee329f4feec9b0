# A small fully constrained robot (not CoGiRo): 8 cables from the corners of a 4 x 4 x 3 m frame
# to the corners of a 0.4 m cube platform, crossed (each cable goes from a frame corner to the
# platform corner on the other level, y swapped), so that the cables can pull the platform in
# every direction (force closure) and keep every cable taut without relying on gravity.
# Tensions by the QP (min |t - t_mid|, any number of cables; the polygon is for m = 8 only and
# would also work here). The controllers' nominal model is this robot's platform (10 kg) with
# friction off from the truth; the gains are CoGiRo's scaled by r^2 (same cable stiffness).
robot:
  name: cube8
  exit_points:                # frame corners a_i [m], base frame (origin: floor centre)
    - [-2.0, -2.0, 0.0]
    - [-2.0,  2.0, 0.0]
    - [ 2.0, -2.0, 0.0]
    - [ 2.0,  2.0, 0.0]
    - [-2.0, -2.0, 3.0]
    - [-2.0,  2.0, 3.0]
    - [ 2.0, -2.0, 3.0]
    - [ 2.0,  2.0, 3.0]
  attachment_points:          # platform corners b_i [m], platform frame (P: cube centre)
    - [-0.2,  0.2,  0.2]      # floor cables to the top corners ...
    - [-0.2, -0.2,  0.2]
    - [ 0.2,  0.2,  0.2]
    - [ 0.2, -0.2,  0.2]
    - [-0.2,  0.2, -0.2]      # ... ceiling cables to the bottom corners, y crossed
    - [-0.2, -0.2, -0.2]
    - [ 0.2,  0.2, -0.2]
    - [ 0.2, -0.2, -0.2]
  winch_ratio: 0.01           # m of cable per motor rad (3 cm drum, 3:1 belt)
  motor_inertia: 0.0005       # kg m^2 at the motor (5 kg reflected on each cable)
  tension_min: 10.0           # N: taut cables
  tension_max: 400.0          # N
  platform_mass: 10.0         # kg
  platform_com: [0.0, 0.0, 0.0]
  platform_inertia:           # kg m^2 at the COM: a uniform 0.4 m cube, m a^2 / 6
    - [0.2667, 0.0, 0.0]
    - [0.0, 0.2667, 0.0]
    - [0.0, 0.0, 0.2667]
plant:
  time_step: 0.0005
  friction:                   # the truth: small winches
    viscous: [0.0010]         # N m s / rad (10 N s/m on the cable)
    dry: [0.05, 0.045, 0.055, 0.05, 0.048, 0.052, 0.05, 0.046]   # N m (about 5 N on the cable)
    mu: 1000.0
payload:                      # a 4 kg tool picked at 2.5 s and put down at 5.5 s
  mass: 4.0
  com: [0.0, 0.0, -0.25]
  box: [0.2, 0.2, 0.1]
  pick_time: 2.5
  drop_time: 5.5
  transition: 0.5
trajectory:                   # a tour of the central workspace, with a 0.1 rad yaw
  - {time: 0.0, pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
  - {time: 0.5, pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
  - {time: 2.0, pose: [0.5, 0.3, 1.2, 0.0, 0.0, 0.1]}
  - {time: 3.5, pose: [0.5, 0.3, 1.2, 0.0, 0.0, 0.1]}
  - {time: 5.0, pose: [-0.4, -0.3, 1.8, 0.0, 0.0, 0.0]}
  - {time: 6.5, pose: [-0.4, -0.3, 1.8, 0.0, 0.0, 0.0]}
  - {time: 8.0, pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
controllers:
  pd: !JointPDConfig
    kp: 6.0                   # N m / rad: 30 * (0.01 / 0.0225)^2, CoGiRo's cable stiffness
    kd: 0.2
  feedforward: !DualSpaceFeedforwardConfig
    kp: 6.0
    kd: 0.2
    nominal:                  # the 10 kg platform; friction off from the truth
      viscous: [0.0015]
      dry: [0.03]
      mu: 1000.0
  adaptive: !DualSpaceAdaptiveConfig
    kp: 6.0
    kd: 0.2
    nominal:
      viscous: [0.0015]
      dry: [0.03]
      mu: 1000.0
    gamma_dry: 0.02
    gamma_viscous: 1.0e-6
    gamma_x: [120.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
    dry_bounds: [0.0, 0.2]
    viscous_bounds: [0.0, 0.005]
    lower_x: [0.0, -10.0, -10.0, -10.0, -5.0, -5.0, -5.0, -5.0, -5.0, -5.0]
    upper_x: [60.0, 10.0, 10.0, 10.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
    lambda0: 10.0
    delta_q: 0.001
    delta_x: 0.1
    s_x_form: unit_consistent
controller: adaptive
control_period: 0.0005
tension_method: qp
duration: 8.0
logging_period: 0.001
