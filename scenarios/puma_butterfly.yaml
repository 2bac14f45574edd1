# Paper Section 4.1.1, Figure 1 (g–l): PUMA 560 tracks the butterfly (20) with scheme (10),
# solved by the RNN (15). Table 3 parameters; θ(0) = 0; 20 s.
/**:
  ros__parameters:
    scenario: puma_butterfly
    robot: puma560
    duration: 20.0
    transient: 5.0
    control_rate_hz: 1000.0
    omega_placement: b0
trajectory_publisher:
  ros__parameters:
    path: butterfly
disturbance_injector:
  ros__parameters:
    kind: none
rnn_controller:
  ros__parameters:
    scheme: scheme10
    solver: rnn
    rnn_mode: converge
    alpha: 21.0
    beta: 7.0
    gamma: 21.0
    kappa1: 20.0
    kappa2: 20.0
    margin: 0.1
    epsilon: 0.002
    position_lower: -4.0
    position_upper: 4.0
    velocity_lower: -4.0
    velocity_upper: 4.0
    acceleration_lower: -4.0
    acceleration_upper: 4.0
    torque_lower: -40.0
    torque_upper: 40.0
plant_sim:
  ros__parameters:
    initial_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
