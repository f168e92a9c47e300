"""The case study of the paper's section 5: the high-speed supercavitating vehicle (HSSV).

* :mod:`~poilc_rs.hssv.vehicle`: the pitch-plane model, rebuilt from the physics (derivation in
  ``docs/vehicle-model.md``), its two presets, the command of eq. 63 and the uncertainty
  bounds of eqs. 66–67; everything in it is also importable from ``poilc_rs.hssv``;
* the reproduction of section 5 (``poilc-rs reproduce``): :mod:`~poilc_rs.hssv.experiments`
  (the ten experiments), :mod:`~poilc_rs.hssv.criteria` (the named thresholds that decide
  each claim), :mod:`~poilc_rs.hssv.report` (results.json → REPORT.md) and
  :mod:`~poilc_rs.hssv.reproduce` (the runner). Those are imported on demand, not here;
* :mod:`~poilc_rs.hssv.tracking`: :func:`design`, a tracking design that converges
  monotonically on the whole uncertainty box of eq. 66 for both presets (also importable from
  ``poilc_rs.hssv``).
"""

from . import tracking, vehicle
from .tracking import *  # noqa: F403
from .vehicle import *  # noqa: F403  (the model is the package's namespace)

__all__ = [*vehicle.__all__, *tracking.__all__]
