"""JSBSim's units in SI: its properties are in feet, pounds and inches."""

__all__ = ["FT", "INCH", "LB"]

#: metres per foot
FT = 0.3048
#: kilograms per pound (mass)
LB = 0.45359237
#: metres per inch
INCH = 0.0254
