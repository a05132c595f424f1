"""Physical models: one small numba function per model, on floats, in SI units.

Each function here is compiled with :func:`numba.njit` and works on scalar
floats so that the lap kernel can inline it. They take only numbers and plain
arrays; they never import the public layer (pydantic models, pandas, the CLI).

Modules
-------
interp      linear interpolation on uniform grids (tables of data)
aero        aerodynamic downforce and drag from speed-dependent data
tyre        friction coefficient with load sensitivity, friction ellipse, axle grip
loads       vertical load, lateral force demand and axle load split
resistance  rolling resistance (Eq. 2) and the gradient force
powertrain  engine speed, full-load torque, fuel flow, gear choice, tractive force,
            equivalent mass of the driveline (Eq. 6)
"""
