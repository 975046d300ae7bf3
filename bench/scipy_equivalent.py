# numpy/scipy equivalent of `sortcell estimate --thickness-mm 48 FILE...` on force recordings
# (header time_s,width_mm,force_n, device "force", 2F-85 pad 37.5 x 22 mm^2 = 825 mm^2): the
# same steps as skills/src/estimate, one JSON line per file (the fields of summary.rs).
# Usage: python3 bench/scipy_equivalent.py DIR   (every DIR/*.csv, sorted)
# Not mirrored: 2F-85 current recordings (dequantize.rs). The fields sortcell computes but does
# not print (compression speed, R^2 of the moduli) are left out.
import glob, json, math, sys, warnings
import numpy as np
from scipy.signal import savgol_filter
from scipy.optimize import curve_fit, OptimizeWarning

L0, AREA_MM2 = 48.0, 37.5 * 22.0
A = AREA_MM2 * 1e-6
MIN_SAMPLES, MIN_FIT, MIN_SPAN, HALF_WINDOW = 10, 6, 0.01, 0.10
warnings.simplefilter("ignore", OptimizeWarning)  # curve_fit's covariance, unused


def read(path):
    """recording.rs parse_csv + error.rs checks (finite, increasing time, count, dropped samples)."""
    with open(path) as fh:
        header = fh.readline().strip()
        if header != "time_s,width_mm,force_n":
            raise ValueError(f"wrong header '{header}' (expected time_s,width_mm,force_n), line 1")
        d = np.loadtxt(fh, delimiter=",", ndmin=2)
    if d.shape[1] != 3 or not np.isfinite(d).all():
        raise ValueError("expected 3 finite numbers per row")
    t, w, f = d.T
    dt = np.diff(t)
    if len(t) < MIN_SAMPLES:
        raise ValueError(f"too few samples: {len(t)} (need at least {MIN_SAMPLES})")
    if (dt <= 0).any():
        raise ValueError(f"non-monotonic time, line {np.argmax(dt <= 0) + 3}")
    median = np.partition(dt, len(dt) // 2)[len(dt) // 2]  # error.rs check_sampling
    if np.count_nonzero(dt > 1.5 * median) > 0.02 * len(dt):
        raise ValueError("dropped samples")
    return t, w, f


def detect_contact(F, w):
    """contact.rs ContactTracker: (contact, end) or None."""
    n, cnt, mean, m2, run, contact, i = len(F), 0, 0.0, 0.0, None, None, 0
    # Until the baseline is frozen (20 samples) the threshold moves: a short sequential loop.
    while i < n and cnt < 20 and contact is None:
        f = float(F[i])
        thr = mean + max(4.0 * math.sqrt(m2 / (cnt - 1)), 0.1) if cnt >= 5 else None
        if thr is None or f <= thr:  # Welford, spikes stay out of the baseline
            cnt += 1
            delta = f - mean
            mean += delta / cnt
            m2 += delta * (f - mean)
        if run and f > run[1]:
            run = (run[0], run[1], run[2] + 1)
        else:
            run = (i, thr, 1) if thr is not None and f > thr else None
        if run and run[2] >= 3:
            contact, thr, confirm = run[0], run[1], i
        i += 1
    if contact is None:
        if cnt < 20:
            return None
        # Frozen threshold: contact is the first of 3 consecutive samples above it.
        thr = mean + max(4.0 * math.sqrt(m2 / (cnt - 1)), 0.1)
        a = F[i:] > thr
        hits = np.flatnonzero(a[:-2] & a[1:-1] & a[2:])
        if not hits.size:
            return None
        contact = i + int(hits[0])
        confirm = contact + 2
    # Loss: first sample of a run of >= 3 at or below thr, confirmed while the gap is >= 1 mm
    # above its minimum since the confirmation; or a shorter such run reaching the end.
    below = F[confirm + 1:] <= thr
    opening = w[confirm + 1:] >= np.minimum.accumulate(w[confirm:])[1:] + 1.0
    idx = np.arange(len(below))
    last_above = np.maximum.accumulate(np.where(below, -1, idx))  # run start - 1
    lost = np.flatnonzero(below & (idx - last_above >= 3) & opening)
    if lost.size:
        return contact, confirm + 2 + int(last_above[lost[0]])
    if below.size and below[-1]:
        return contact, confirm + 2 + int(last_above[-1])
    return contact, n


def line(x, y):
    """ols.rs fit_line with moduli.rs checks: OLS slope (with intercept) and R^2, or None."""
    if len(x) < MIN_FIT or np.ptp(x) < MIN_SPAN:
        return None
    dx, dy = x - x.mean(), y - y.mean()
    vxx, vxy, vyy = dx @ dx, dx @ dy, dy @ dy
    if vxx <= 0:
        return None
    return vxy / vxx, (min(vxy * vxy / (vxx * vyy), 1.0) if vyy > 0 else 1.0)


def normal_solve(X, y, wt=None):
    """ols.rs NormalSums::solve: (weighted) normal equations, equilibrated Cholesky, None when
    collinear (a pivot below 1e-7)."""
    if len(y) < X.shape[1]:
        return None
    Xw = X if wt is None else X * wt[:, None]
    xtx, xty = Xw.T @ X, Xw.T @ y
    diag = np.diag(xtx)
    if not (np.isfinite(diag) & (diag > 0)).all():
        return None
    d = 1.0 / np.sqrt(diag)
    scaled = xtx * np.outer(d, d)
    try:
        if (np.diag(np.linalg.cholesky(scaled)) < 1e-7).any():
            return None
    except np.linalg.LinAlgError:
        return None
    b = np.linalg.solve(scaled, xty * d) * d
    return b if np.isfinite(b).all() else None


def r_squared(y, fitted):
    """ols.rs r_squared."""
    ss_res, ss_tot = np.sum((y - fitted) ** 2), np.sum((y - y.mean()) ** 2)
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)


def kelvin_voigt(e, s, r):
    """kelvin_voigt.rs: stress = K strain + eta rate (K strain without a rate)."""
    if len(e) < MIN_FIT or np.ptp(e) < MIN_SPAN:
        return None
    X = np.column_stack([e, r]) if r is not None else e[:, None]
    b = normal_solve(X, s)
    if b is None:
        return None
    return {"k_pa": b[0], "eta_pa_s": b[1] if r is not None else None, "r2": r_squared(s, X @ b)}


# hunt_crossley.rs model in ln strain: stress = exp(n ln e) (K + eta rate), with its Jacobian.
def hc(X, k, eta, n):
    return np.exp(n * X[0]) * (k + eta * X[1])


def hc_jac(X, k, eta, n):
    en = np.exp(n * X[0])
    return np.column_stack([en, en * X[1], X[0] * en * (k + eta * X[1])])


def hc_elastic(le, k, n):
    return k * np.exp(n * le)


def hc_elastic_jac(le, k, n):
    en = np.exp(n * le)
    return np.column_stack([en, le * k * en])


def hunt_crossley(e, s, r):
    """hunt_crossley.rs: stress-weighted log-form guess, then curve_fit (LM) in stress space."""
    if len(e) < MIN_FIT or np.ptp(e) < MIN_SPAN or (e <= 0).any():
        return None
    le, pos = np.log(e), s > 0
    cols = [np.ones(len(e)), le] + ([r] if r is not None else [])
    b = normal_solve(np.column_stack(cols)[pos], np.log(s[pos]), s[pos] ** 2)
    if b is None:
        return None
    k0, n0 = math.exp(b[0]), min(max(b[1], 0.05), 10.0)
    try:
        if r is not None:
            eta0 = b[2] * k0
            if not (math.isfinite(k0) and math.isfinite(eta0)) or np.abs(r).max() <= 0:
                return None
            X = np.vstack([le, r])
            (k, eta, n), _ = curve_fit(hc, X, s, p0=(k0, eta0, n0), jac=hc_jac, method="lm")
            fitted = hc(X, k, eta, n)
        else:
            if not math.isfinite(k0):
                return None
            (k, n), _ = curve_fit(hc_elastic, le, s, p0=(k0, n0), jac=hc_elastic_jac, method="lm")
            eta, fitted = None, hc_elastic(le, k, n)
    except RuntimeError:  # no convergence within maxfev
        return None
    r2 = r_squared(s, fitted)
    ok = k > 0 and 0 < n <= 20 and all(map(math.isfinite, (k, n, r2) + ((eta,) if r is not None else ())))
    return {"k_pa": k, "eta_pa_s": eta, "n": n, "r2": r2} if ok else None


def estimate(path):
    t, w, F = read(path)
    span = detect_contact(F, w)
    if span is None:
        raise ValueError("no contact: the force never rose clearly above the free-air baseline")
    c, end = span
    # curve.rs build_curve: strain, stress, first peak of strain, SG chain-rule strain rate.
    e, s = (L0 - w[c:end]) / L0, F[c:end] / A
    peak = int(np.argmax(e))
    window = min(max(((peak + 1) // 10) | 1, 5), 31, len(t) if len(t) % 2 else len(t) - 1)
    rate, guard = None, 0
    if window > 2:
        dw = savgol_filter(w, window, 2, deriv=1, mode="interp")[c:end]
        dt = savgol_filter(t, window, 2, deriv=1, mode="interp")[c:end]
        if (dt > 0).all():
            rate, guard = -(dw / dt) / L0, window // 2
    # moduli.rs over the compression (contact..=peak).
    ec, sc = e[: peak + 1], s[: peak + 1]
    linear = line(ec, sc)
    moduli = {}
    for key, at in (("0.00", 0.0), ("0.05", 0.05), ("0.40", 0.40), ("0.70", 0.70)):
        m = np.abs(ec - at) <= HALF_WINDOW
        fit = line(ec[m], sc[m]) if at <= ec.max() else None
        moduli[key] = fit[0] if fit else None
    # curve.rs fit_set: strain > 0 and (with a rate) farther than guard from the peak; the
    # rate is used only with >= 6 compression and >= 6 release samples.
    keep = e > 0
    if rate is not None:
        keep &= np.abs(np.arange(len(e)) - peak) > guard
    n_comp, n_rel = np.count_nonzero(keep[: peak + 1]), np.count_nonzero(keep[peak + 1:])
    fr = rate[keep] if rate is not None and n_comp >= MIN_FIT and n_rel >= MIN_FIT else None
    fe, fs = e[keep], s[keep]
    # hysteresis.rs: loop energy sum 0.5 (F_i + F_i+1)(w_i - w_i+1) 1e-3, with >= 2 release samples.
    energy = -np.trapezoid(F[c:end], w[c:end]) * 1e-3 if len(e) - peak - 1 >= 2 else None
    return {
        "file": path, "device": "force", "samples": len(t), "contact_width_mm": w[c],
        "contact_area_mm2": AREA_MM2, "max_strain": e[peak], "max_force_n": F[c:end].max(),
        "linear_modulus_pa": linear[0] if linear else None, "moduli_pa": moduli,
        "kelvin_voigt": kelvin_voigt(fe, fs, fr), "hunt_crossley": hunt_crossley(fe, fs, fr),
        "hysteresis_energy_j": energy,
    }


failed = False
for path in sorted(glob.glob(sys.argv[1] + "/*.csv")):
    try:
        out = estimate(path)
    except (OSError, ValueError) as err:  # like sortcell: an error line, then the next file
        out, failed = {"file": path, "error": str(err)}, True
    print(json.dumps(out, separators=(",", ":")))
sys.exit(1 if failed else 0)
