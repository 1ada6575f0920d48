# The paper's experiments (its figures 2-8), run by `quadmanip reproduce`.
# Gains per axis (x, y, z alike): masses kg, stiffness N/m, damping N s/m, the paper's values.
# Each run starts at rest after `settle` seconds under the controller; the force starts at its onset.
settle: 0.5                      # [s] controller holds the stance before t = 0
trot_warmup: 2.0                 # [s] trot runs: trot without push after the settle, then anchor t = 0 mid-trot
runs:
  fig2-low:     {figure: fig2, base: [4, 1000, 126.5], ee: [4, 500, 90], force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 0.2}, duration: 6.0}
  fig2-nominal: {figure: fig2, base: [92, 1000, 610],  ee: [4, 500, 90], force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 0.2}, duration: 6.0}
  fig2-high:    {figure: fig2, base: [184, 1000, 858], ee: [4, 500, 90], force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 0.2}, duration: 6.0}
  # Chirps 0 -> 5 Hz (the paper gives no amplitude: 30 N keeps the wrist inside its 9 N m along y).
  fig3-x-low:     {figure: fig3, base: [4, 1000, 126.5], ee: [4, 500, 90], force: {kind: chirp, amplitude: 30, axis: x, f0: 0, f1: 5, duration: 10, onset: 0.2}, duration: 11.0}
  fig3-x-nominal: {figure: fig3, base: [92, 1000, 610],  ee: [4, 500, 90], force: {kind: chirp, amplitude: 30, axis: x, f0: 0, f1: 5, duration: 10, onset: 0.2}, duration: 11.0}
  fig3-x-high:    {figure: fig3, base: [184, 1000, 858], ee: [4, 500, 90], force: {kind: chirp, amplitude: 30, axis: x, f0: 0, f1: 5, duration: 10, onset: 0.2}, duration: 11.0}
  fig3-y-low:     {figure: fig3, base: [4, 1000, 126.5], ee: [4, 500, 90], force: {kind: chirp, amplitude: 30, axis: y, f0: 0, f1: 5, duration: 10, onset: 0.2}, duration: 11.0}
  fig3-y-nominal: {figure: fig3, base: [92, 1000, 610],  ee: [4, 500, 90], force: {kind: chirp, amplitude: 30, axis: y, f0: 0, f1: 5, duration: 10, onset: 0.2}, duration: 11.0}
  fig3-y-high:    {figure: fig3, base: [184, 1000, 858], ee: [4, 500, 90], force: {kind: chirp, amplitude: 30, axis: y, f0: 0, f1: 5, duration: 10, onset: 0.2}, duration: 11.0}
  fig5-low:     {figure: fig5, base: [92, 1000, 610], ee: [0.4, 500, 29], force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 0.2}, duration: 6.0}
  fig5-nominal: {figure: fig5, base: [92, 1000, 610], ee: [4, 500, 90],   force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 0.2}, duration: 6.0}
  fig5-high:    {figure: fig5, base: [92, 1000, 610], ee: [10, 500, 142], force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 0.2}, duration: 6.0}
  # Trotting in place, 50 N step along x after 1 s, then 10 s of trot. GP1 {0.55, 1.4}, GP2 {0.65, 1.4},
  # GP3 {0.55, 1.8}, GP4 {0.65, 1.8}; fig6 low EE inertia (0.4 kg), fig7 high (10 kg).
  fig6-gp1: {figure: fig6, base: [92, 1000, 610], ee: [0.4, 500, 29], gait: {duty_factor: 0.55, step_frequency: 1.4}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig6-gp2: {figure: fig6, base: [92, 1000, 610], ee: [0.4, 500, 29], gait: {duty_factor: 0.65, step_frequency: 1.4}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig6-gp3: {figure: fig6, base: [92, 1000, 610], ee: [0.4, 500, 29], gait: {duty_factor: 0.55, step_frequency: 1.8}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig6-gp4: {figure: fig6, base: [92, 1000, 610], ee: [0.4, 500, 29], gait: {duty_factor: 0.65, step_frequency: 1.8}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig7-gp1: {figure: fig7, base: [92, 1000, 610], ee: [10, 500, 142], gait: {duty_factor: 0.55, step_frequency: 1.4}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig7-gp2: {figure: fig7, base: [92, 1000, 610], ee: [10, 500, 142], gait: {duty_factor: 0.65, step_frequency: 1.4}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig7-gp3: {figure: fig7, base: [92, 1000, 610], ee: [10, 500, 142], gait: {duty_factor: 0.55, step_frequency: 1.8}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
  fig7-gp4: {figure: fig7, base: [92, 1000, 610], ee: [10, 500, 142], gait: {duty_factor: 0.65, step_frequency: 1.8}, force: {kind: step, magnitude: 50, direction: [1, 0, 0], onset: 1.0}, duration: 11.0}
