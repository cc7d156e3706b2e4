# A rigid pendulum in the vertical plane: a uniform 0.5 m, 1 kg rod (I about the pivot mL^2/3)
# with a 0.5 kg point mass at its end. Gravity along -y of the base frame.
name: pendulum
gravity: [0.0, -9.81]
chain:
  - joint: {name: j1, rotor_inertia: 0.002}
  - body: {name: rod, length: 0.5, mass: 1.0, first_moment: 0.25, inertia: 0.0833333333333333}
payload: {mass: 0.5}
