"""Commissioning CiA 402 drives off the cyclic path, with the canopen package (EDS, SDO, NMT)."""
