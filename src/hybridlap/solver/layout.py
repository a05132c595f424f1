"""Index layout of the float parameter vector that the lap kernel reads.

The public layer (:mod:`hybridlap.vehicle.pack`) fills a float64 vector ``p``
with these indices, in SI units. Kept free of any import so that the numba core
can use the constants as compile-time integers.
"""

MASS = 0               # total vehicle mass with driver, fuel and KERS [kg]
AIR_DENSITY = 1        # [kg/m³]
FRONT_WEIGHT = 2       # static front weight fraction [-]
WHEELBASE = 3          # [m]
CG_HEIGHT = 4          # [m]
AERO_FRONT = 5         # front share of downforce [-]
MU_LATERAL = 6         # [-]
MU_TRACTION = 7        # [-]
MU_BRAKING = 8         # [-]
LOAD_SENSITIVITY = 9   # [-]
NOMINAL_LOAD = 10      # per tyre [N]
ROLL_F0 = 11           # [-]
ROLL_K = 12            # [s²/m²]
WHEEL_RADIUS = 13      # [m]
FINAL_DRIVE = 14       # [-]
EFFICIENCY = 15        # driveline efficiency [-]
SHIFT_TIME = 16        # torque interruption per shift [s]
UPSHIFT_SPEED = 17     # engine speed threshold [rad/s]
DOWNSHIFT_SPEED = 18   # [rad/s]
REV_LIMIT = 19         # [rad/s]
LAUNCH_SPEED = 20      # clutch-slip engine speed at launch [rad/s]
SPEED_BOUND = 21       # upper bound of the cornering-speed search [m/s]
AERO_V0 = 22           # aero table grid origin [m/s]
AERO_DV = 23           # inverse of the aero table grid spacing [s/m]
ENGINE_W0 = 24         # torque tables grid origin [rad/s]
ENGINE_DW = 25         # inverse spacing [s/rad]
FUEL_W0 = 26           # fuel map speed grid origin [rad/s]
FUEL_DW = 27           # inverse spacing [s/rad]
FUEL_T0 = 28           # fuel map torque grid origin [N·m]
FUEL_DT = 29           # inverse spacing [1/(N·m)]
BRAKE_TO_LATERAL = 30  # mu_braking / mu_lateral [-] (same load sensitivity)
N_PARAMS = 31

# Segment modes written by the kernel
MODE_BRAKING = -1
MODE_COAST = 0
MODE_TRACTION = 1
