schema_version: 1
name: pour
description: >-
  Pour from a grasped container into a target (Fig. 4.1): translational control with the
  container upright; within 0.3 m (horizontally) its tip tilts towards the target as a function
  of distance; past 0.45 rad of tilt the tip is held above the opening and the user tilts it
  with the pour mapping (§4.2.2) and sets the height. Tilting back upright leaves 'pour'.
entities:
  grasped: {class: _container, attached: true}
  target: {class: _container}
parameters:
  k_trans: 0.08
  k_rot: 0.4
correction: {entity: target, mapping: [tx, ty, tz, 0, 0, 0]}
start: translational
states:
  translational:
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, x]          # the container stays upright
        frame: grasped.tip_frame
    transitions:
      - to: tilt_towards_target              # listing 4.1: horizontal distance below 0.3 m
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: {origin_frame: target.tip_frame, orientation: world},
                      function: EuclideanDistance, mapping: [1, 1, 0, 0, 0, 0], range: [0.3, .inf]}
      - to: exit
        predicates: [{trigger: true}]
  tilt_towards_target:
    parameters:
      velocity_limit_mode: synchronized      # translation waits for the distance-dependent tilt
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - function: tilt_towards
        frame: grasped.tip_frame
        target: target.tip_frame
        distance: [0.03, 0.3]                # m, horizontal
        angle: [0.5, 0.0]                    # rad of tilt at those distances
    transitions:
      - to: pour
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: world, function: TiltAngle,
                      mapping: [0, 0, 0, 1, 1, 1], range: [-.inf, 0.45]}
      - to: translational                    # backtracking (hysteresis: 0.32 > 0.3)
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: {origin_frame: target.tip_frame, orientation: world},
                      function: EuclideanDistance, mapping: [1, 1, 0, 0, 0, 0], range: [-.inf, 0.32]}
  pour:
    parameters:
      velocity_limit_mode: synchronized      # the tip stays on its line while rotating about it
    input_mapping:
      - function: pour                       # rotation about the tip from [u1, u2, 0] · x_F
        frame: grasped.tip_frame
        target: target.tip_frame
      - mapping: [0, 0, .5tz, 0, 0, 0]       # height above the target
    active_constraints:
      - explicit_model:                      # the tip stays above the opening's centre
          name: Line
          frame: grasped.tip_frame
          kwargs:
            point: {origin_frame: target.tip_frame, axis: position}
            direction: {origin_frame: world, axis: Z}
            range: [0.02, 0.25]
    transitions:
      - to: upright
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: world, function: TiltAngle,
                      mapping: [0, 0, 0, 1, 1, 1], range: [0.15, .inf]}
  upright:
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, x]
        frame: grasped.tip_frame
    transitions:
      - to: exit
        predicates: [{trigger: true}]
      - to: translational                    # moved away: pouring again is possible
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: {origin_frame: target.tip_frame, orientation: world},
                      function: EuclideanDistance, mapping: [1, 1, 0, 0, 0, 0], range: [-.inf, 0.35]}
