"""Controller and estimator design (ch. 4–7): the output-derivative LQR in the continuous
or delta domain (6.16–6.23), its Kalman dual (6.4), integrator and resonator augmentation,
and the time-response metrics of the tuning sweeps."""
from __future__ import annotations

from .tuning import (delta_from_z, continuous_lqr, delta_lqr, OutputDerivativeModel, extend, TunedGain,
                     output_derivative_lqr, with_integrator, with_resonator, DualEstimator, dual_estimator)
from .metrics import step_metrics, decay_metrics
from .lifted import ControlModel, control_model, lifted_control_model, minimal_realisation, pbh_map

__all__ = ["delta_from_z", "continuous_lqr", "delta_lqr", "OutputDerivativeModel", "extend", "TunedGain",
           "output_derivative_lqr", "with_integrator", "with_resonator", "DualEstimator", "dual_estimator",
           "step_metrics", "decay_metrics", "ControlModel",
           "control_model", "lifted_control_model", "minimal_realisation", "pbh_map"]
