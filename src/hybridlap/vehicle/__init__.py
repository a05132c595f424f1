"""The vehicle model: validated car parameters and their kernel form."""

from .model import KMH, RPM, Car, list_cars, load_car
from .pack import CarArrays, pack_car

__all__ = ["Car", "CarArrays", "KMH", "RPM", "list_cars", "load_car", "pack_car"]
