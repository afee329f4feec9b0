"""What the simulated robot can be beyond the controllers' model: the plant's options and their
models. A new plant model's option type and its compiled kernel go here.

- `cables`: rigid or elastic cables, the drawing-point (capstan) friction, the lumped cable mass;
- `catenary`: cables that sag, Irvine's elastic catenary, its stiffness and static analysis;
- `tension_sensors`: where the tension sensors sit, their noise, bias and quantisation;
- `homing`: the encoders' zero (homed under load or unstretched);
- `calibration`: the true geometry against the controllers' nominal one.
"""
