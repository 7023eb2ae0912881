"""Calibration: fitting a scene's parameters to measured marker positions (issue 36).

A calibration scene is a forward scene with a ``[calibration]`` table (docs/calibration.md):
the parameters to fit (Young's modulus over a stretch of the robot, each motor's zero or
pretension, each tendon's EA, angle and offset, disc masses, gravity, the tracker's
frame, a marker's offset), each with bounds and an optional prior, and the measurements
(CSV files of motor commands and marker positions, a training and a validation split).
:mod:`.parameters` owns the parameters and the model values they set;
:mod:`.measurements` the recorded rows; :mod:`.predict` the equilibrium of every row and
its exact derivatives with respect to the parameters (a cable's routing:
:mod:`.cable_geometry`), on several processes :mod:`.parallel`; :mod:`.fit` the
weighted least-squares fit, its covariance and what the data cannot identify;
:mod:`.read` the table; :mod:`.run` the two stages and the predictions; :mod:`.report`
what is written; :mod:`.synthetic` rows generated from known parameters.
May import every layer up to :mod:`ancf_opt.output`; only the command line and the
benchmarks import it.
"""
from __future__ import annotations

from .fit import Fit, fit_parameters
from .measurements import Measurements
from .parameters import Parameter
from .predict import Predictor
from .prediction import Prediction

__all__ = ["Fit", "Measurements", "Parameter", "Prediction", "Predictor", "fit_parameters"]
