name: guiding-paper
task:
  kind: guiding
  physics_dt: 0.05
  solver_iterations: 10
  collision_slop: 0.001
  time_limit: 300.0
  arena:
    size: 3.0
    wall_height: 0.4
    wall_thickness: 0.05
    cage_inner: 0.6
    cage_wall_thickness: 0.03
    cage_wall_height: 0.3
  robot:
    length: 0.25
    width: 0.12
    height: 0.08
    mass: 0.855
    wheel_width: 0.01
    top_speed: 0.2
    track_gauge: 0.12
    drive_force: 5.0
    drive_torque: 1.0
    heading_gain: 3.0
  camera:
    fov: 2.0
    width: 128
    image_height: 32
    height: 0.25
    horizon_row: 10.0
    head_offset: 0.1
    neck_max: 1.5707963267948966
    neck_speed: 2.0
    ambient: 0.8
    light_angle: -2.2
  palette:
    guided_body:
    - 245
    - 245
    - 245
    led_front:
    - 255
    - 40
    - 40
    led_back:
    - 40
    - 90
    - 255
    cage:
    - 40
    - 180
    - 70
    wall:
    - 140
    - 140
    - 140
    floor:
    - 105
    - 95
    - 85
    sky:
    - 55
    - 55
    - 65
  leds:
    offset: 0.1
    height: 0.11
    radius: 0.02
  guided:
    ir_angle: 0.5235987755982988
    ir_range: 0.2
    avoid_turn_speed: 0.15
    approach_radius: 0.3
    flee_turn: 0.7853981633974483
    home_speed: 0.2
    flee_speed: 0.2
    slow_radius: 0.3
    stop_radius: 0.03
  perception:
    body_lo:
    - 185
    - 185
    - 185
    body_hi:
    - 255
    - 255
    - 255
    led_front_lo:
    - 200
    - 0
    - 0
    led_front_hi:
    - 255
    - 110
    - 110
    led_back_lo:
    - 0
    - 0
    - 200
    led_back_hi:
    - 110
    - 160
    - 255
    cage_lo:
    - 0
    - 120
    - 0
    cage_hi:
    - 100
    - 255
    - 120
    min_area: 2
    led_min_area: 1
    lone_led_centring: 0.25
    canny_low: 50.0
    canny_high: 150.0
    hough_votes: 3
    corner_margin: 2.0
    hough_max_theta: 0.05
  primitives:
    durations:
    - 1.0
    - 1.0
    - 2.0
    - 2.0
    - 1.0
    - 1.0
    - 5.0
    - 1.0
    approach_stop: 0.25
    track_period: 0.5
    orbit_gain: 1.0
    search_period: 0.25
    search_centre_tolerance: 0.15
  rewards:
    overlap: 0.1
    approach: 1.0
    success: 10.0
  start:
    guided_radius: 0.3
    wall_margin: 0.25
    min_separation: 0.5
learners:
  sarsa1:
    kind: td
    target: sarsa
    layers:
    - inputs:
        neck: 3
        guided_u: 5
        cage_u: 5
      weight: 1.0
      step_size: 0.08
    bias: 0.007
    epsilon: 0.05
    gamma: 0.95
  sarsa2:
    kind: td
    target: sarsa
    layers:
    - inputs:
        neck: 3
        guided_u: 5
        cage_u: 5
        guided_cos: 3
        guided_sin: 3
        predicted: 3
      weight: 1.0
      step_size: 0.08
    bias: 0.007
    epsilon: 0.05
    gamma: 0.95
  mlrl:
    kind: td
    target: sarsa
    layers:
    - inputs:
        neck: 3
        guided_u: 5
        cage_u: 5
      weight: 1.0
      step_size: 0.08
    - inputs:
        neck: 3
        guided_u: 5
        cage_u: 5
        guided_cos: 3
        guided_sin: 3
        predicted: 3
      weight: 1.0
      step_size: 0.08
    bias: 0.007
    epsilon: 0.05
    gamma: 0.95
seeds: 20
trials: 9000
summary_window: 50
seeds_per_unit: 1
engine: numba
predictor:
  inputs:
    guided_u: 6
    guided_cos: 5
    guided_sin: 5
    cage_u: 4
  training_time: 36000.0
  training_primitives:
  - 0
  - 1
  - 2
  - 3
  - 4
  stay_within: 0.6
  holdout: 0.2
  seed: 0
  output_range: 0.2
  cache_dir: results/.artefacts
