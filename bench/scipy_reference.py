# Minimal numpy/scipy estimate for the benchmark: one Savitzky-Golay derivative and one
# curve_fit of Hunt-Crossley per file. It does less than `sortcell estimate` (no checks,
# contact detection, moduli, Kelvin-Voigt or hysteresis); bench/scipy_equivalent.py does the
# same work.
import sys, glob, numpy as np
from scipy.signal import savgol_filter
from scipy.optimize import curve_fit
L0, A = 48.0, 825e-6
def hc(X, k, eta, n):
    e, r = X
    return np.power(e, n) * (k + eta * r)
for f in sorted(glob.glob(sys.argv[1] + "/*.csv")):
    d = np.loadtxt(f, delimiter=",", skiprows=1)
    t, w, F = d[:, 0], d[:, 1], d[:, 2]
    e = (L0 - w) / L0
    dt = np.mean(np.diff(t))
    r = savgol_filter(-w / L0, 31, 2, deriv=1, delta=dt)
    m = (e > 0) & (F > 0.1)
    s = F[m] / A
    p, _ = curve_fit(hc, (e[m], r[m]), s, p0=(1e4, 1e4, 0.5), maxfev=10000)
    print(f, p)
