"""Prediction of the external variables and the fuel cut-off flag from GPS and a digital map."""
