# A rigid planar 2R arm in the vertical plane, with off-axis mass (first_moment_y), an offset
# elbow and an offset end effector, so every term of the rigid chain is exercised.
name: planar_2r
gravity: [0.0, -9.81]
chain:
  - joint: {name: shoulder, rotor_inertia: 0.05}
  - body: {name: upper, length: 0.4, mass: 2.0, first_moment: 0.4, first_moment_y: 0.02,
           inertia: 0.11, offset: [0.4, 0.03]}
  - joint: {name: elbow, rotor_inertia: 0.02}
  - body: {name: fore, length: 0.3, mass: 1.2, first_moment: 0.18, inertia: 0.036}
payload: {mass: 0.8, first_moment: 0.04, inertia: 0.004}
end_effector: {offset: [0.05, 0.01]}
