"""uwscene: dynamic simulation of underwater vehicle-manipulators from UWSim scenes."""
__version__ = "0.1.0"
