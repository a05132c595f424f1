"""Analyses built on the models and the lap solver (SAE 2008-01-2964, "Basic calculations").

Modules
-------
power_flows   Eqs. (1)-(5): drag, rolling resistance, vertical load, tyre braking power and
              the split of the deceleration power; the power flows against speed (Fig. 4)
              and the straight-line maximum braking manoeuvre (Fig. 5)
recoverable   the braking energy per lap that a KERS could recover, per circuit

Library code: it raises (see :mod:`hybridlap.exceptions`), never prints, and
logs through the ``hybridlap`` logger only.
"""

from .power_flows import (BrakingManoeuvre, braking_manoeuvre, deceleration_power_split,
                          drag_power, harvest_efficiency, harvest_power_limit,
                          max_braking_power, normal_load,
                          power_flows, rolling_power)
from .recoverable import RecoverableEnergy, recoverable_energy

__all__ = ["drag_power", "rolling_power", "normal_load", "max_braking_power",
           "deceleration_power_split", "power_flows", "braking_manoeuvre", "BrakingManoeuvre",
           "harvest_efficiency", "harvest_power_limit", "recoverable_energy", "RecoverableEnergy"]
