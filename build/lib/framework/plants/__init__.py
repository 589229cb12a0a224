"""Plants a ControlLoop can be run against: the framework's own (Pinocchio, RK4) and MuJoCo.

Each has the same small interface (``plant.py``): ``reset(q, v)``, ``step(tau)``
over one control period, and the state it exposes (``position``,
``velocity``, ``time``) and measures (``measure()``: the sensor's reading).
"""

from .pinocchio import PinocchioPlant
from .plant import PlantBackend

__all__ = ["PinocchioPlant", "PlantBackend"]
