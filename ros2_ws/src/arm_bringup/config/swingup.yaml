# Parameters of the whole swing-up graph (ROS 2 layout: node name -> ros__parameters).
# Read by launch/swingup.launch.py (ros2 launch) and by `armctl launch arm_bringup swingup`.
# Numbers may be written as ints or floats: every numeric parameter is dynamically typed.
sim_node:
  ros__parameters:
    model: lai2011_table1
    rate_hz: 1000.0
    dt: 0.0                      # 0 = one RK4 step per period
    initial_state: [3.141592653589793, 0.0, 0.39269908169872414, 0.0, 0.0, 0.0]
    command_timeout: 0.1         # s of sim time without a command -> zero torque
    torque_limits: [30.0, 40.0]  # plant saturation, active joints 1 and 3 (N m)
    noise_position: 0.0
    noise_velocity: 0.0
    seed: 0
    lockstep: true               # deterministic, faster than real time
    lockstep_timeout: 5.0         # generous: a stalled (not dead) controller keeps the run exact
    start_subscribers: 2         # swingup and graph_recorder listen before t = 0
    publish_clock: true
    clock_rate_hz: 100.0         # /clock at 100 Hz of sim time: a write per step halves the speed
    energy_rate_hz: 50.0

swingup:
  ros__parameters:
    model: lai2011_table1
    # torque_limited balances from the paper's x0 within 30 / 40 N m at t = 9.2 s (its
    # swing-up plan, |dq| <= 20 rad/s, is shipped package data: the node is ready in about a
    # second; other limits are planned once and cached under $XDG_CACHE_HOME). The
    # alternative, --set swingup.controller=lai2011, uses the section below: with the paper's
    # printed eta1 = 0.058 and these 30 / 40 N m limits the latched law does not balance within
    # 100 s at 1 kHz (it first enters Sigma2 at 209.5 s and the saturated LQR loses the arm;
    # unlimited it balances at 87.2 s: lai2011 reproduction report); eta1 = 0.58 latched
    # balances at 24.7 s. latched keeps balance once entered (Lai 2011 has no exit from
    # Sigma2); lai2011.safety_angle (rad) opts in to a fall-back to swing-up (not in the paper).
    controller: torque_limited
    torque_limits: [30.0, 40.0]
    status_rate_hz: 50.0
    compute_time_in_status: true
    wait_for_recorder: true      # the first command waits until graph_recorder listens
    lai2011:
      policy: latched
      eta1: 0.58

controllability_server:
  ros__parameters:
    model: lai2011_table1

graph_recorder:
  ros__parameters:
    output: bag                  # the launchers pass DIR/bag
    storage: mcap
    hold_s: 2.0                  # stop once balance was held this long (sim time); 0 = never
    max_sim_time: 60.0           # stop at this sim time in any case; 0 = never
    pair_commands: true          # lockstep: command k is stamped with state k's time
