"""Chamber flux from a concentration series, with the conventions of the R package gasfluxes
(Fuß and Hüppi): linear (OLS), robust linear (Huber M-estimator as MASS::rlm), HMR (Pedersen et
al. 2010) and the kappa.max selection (Hüppi et al. 2018).

Pure numerics: numpy, scipy and statsmodels only, nothing of the robot. Each model is one
function returning a flat record with its diagnostics (``linear_fit``, ``robust_fit``,
``hmr_fit``); selection is a separate step (``select_kappa_max``); ``flux_of`` runs them all on
one series. Beside them: gasfluxes' simulated f_detect and the MDF (``detect``), a goFlux-style
best.flux selection (``best``), the automatic dead band (``deadband``) and a running fit cheap
enough for every second (``running``). f0 is dC/dt at t = 0 times V/A, in the units of its input: C in µg N m⁻³, t in h and
V/A in m give µg N m⁻² h⁻¹."""
from missionbot.flux.best import BestFlux, select_best_flux
from missionbot.flux.deadband import DeadBand, auto_dead_band
from missionbot.flux.detect import f_detect, mdf
from missionbot.flux.running import RunningFit, running_fit
from missionbot.flux.fits import LinearFit, RobustFit, linear_fit, robust_fit
from missionbot.flux.hmr import HmrFit, hmr_fit
from missionbot.flux.select import Selection, detection_limit, select_kappa_max
from missionbot.flux.series import FluxRecord, Series, SeriesError, check_series, flux_of
from missionbot.flux.units import ppb_to_ug_n_per_m3

__all__ = ["LinearFit", "RobustFit", "HmrFit", "Selection", "FluxRecord", "Series", "SeriesError",
           "linear_fit", "robust_fit", "hmr_fit", "select_kappa_max", "detection_limit", "check_series",
           "flux_of", "ppb_to_ug_n_per_m3", "f_detect", "mdf", "BestFlux", "select_best_flux", "DeadBand",
           "auto_dead_band", "RunningFit", "running_fit"]
