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
BRAKE_FRONT = 31       # front share of friction braking (brake balance) [-]
TRACTION_TO_LATERAL = 32  # mu_traction / mu_lateral [-] (same load sensitivity)
OVERRUN_FLOW = 33      # fuel flow with the throttle closed [kg/s]
N_PARAMS = 34

# ---- KERS parameter tuple (kernel argument ``kp``), SI units ----
K_ON = 0               # 1 when a KERS is fitted
K_TYPE = 1             # 0 electric, 1 flywheel
K_POSITION = 2         # 0 engine side (E1), 1 gearbox output (E2, M1), 2 half-shafts (E3)
K_RATIO = 3            # motor (or CVT input) speed per wheel speed; E1: per engine speed [-]
K_MAX_POWER = 4        # shaft power of all motors, or the CVT rating [W]
K_MAX_TORQUE = 5       # torque of all motors [N·m] (inf for the flywheel)
K_MAX_SPEED = 6        # motor speed limit [rad/s] (inf for the flywheel)
K_TRANS_EFF = 7        # transmission efficiency motor <-> wheels (E1 includes the gearbox; M1 the CVT) [-]
K_CAPACITANCE = 8      # [F]
K_RESISTANCE = 9       # supercapacitor internal resistance [ohm]
K_E_MAX = 10           # upper end of the usable store window, absolute stored energy [J]
K_E_MIN = 11           # lower end [J] (raised by a rule window)
K_FLY_INERTIA = 12     # [kg·m²]
K_FLY_LOSS_A = 13      # spin-loss torque, constant part [N·m]
K_FLY_LOSS_B = 14      # spin-loss torque per flywheel speed [N·m·s/rad]
K_CVT_RMIN = 15        # flywheel speed / CVT input speed, lower bound [-]
K_CVT_RMAX = 16        # upper bound [-]
K_EFF_W0 = 17          # electrical efficiency table grid origin, motor speed [rad/s]
K_EFF_DW = 18          # inverse spacing [s/rad]
R_POWER = 19           # rule power limit [W]
R_POWER_AT_MOTOR = 20  # 1: measured at the motor shaft, 0: at the wheels
R_RELEASE = 21         # rule release limit per lap [J]
R_RELEASE_AT_STORE = 22  # 1: measured out of the store, 0: at the wheels
R_RECOVERY = 23        # rule recovery limit per lap [J] (inf when absent)
R_RECOVERY_AT_STORE = 24  # 1: measured into the store, 0: at the wheels
R_CAP_V0 = 25          # speed power-cap table grid origin [m/s]
R_CAP_DV = 26          # inverse spacing [s/m]
K_ENFORCE_REAR = 27    # 1: KERS harvest is cut to keep the rear axle within its friction limit
K_SMART = 28           # 1: no deployment where the engine alone saturates the rear tyres
N_KERS_PARAMS = 29

# KERS state vector (kernel argument ``state``)
S_ENERGY = 0           # stored energy, absolute [J]
S_RELEASED = 1         # released this lap, at the rule's point [J]
S_RECOVERED = 2        # recovered this lap, at the rule's point [J]
N_STATE = 3

# Segment modes written by the kernel
MODE_BRAKING = -1
MODE_COAST = 0
MODE_TRACTION = 1
