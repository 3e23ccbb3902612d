"""Spectral centroid of the end-effector acceleration over a sliding window (thesis method 9,
eq. 4.67-4.70).

The last n_p samples of the acceleration along x, y, z, taken every Tc, are Fourier
transformed; with f_c = 1/Tc the highest observable frequency is f_max = f_c/2 (4.67) and
the resolution Delta f = 1/(n_p Tc) (4.68). The power spectral density of each axis is
PSD = A* A / Delta f (4.69), with A the spectrum of the windowed segment, and its centroid

    f_bar_j = sum_i f_i PSD_i / sum_i PSD_i,   i = 1 .. n_p/2                   (4.70)

(the thesis counts i from 1 in MATLAB's way: f_1 = 0, the DC bin, up to (n_p/2 - 1) Delta f).

Two things the thesis leaves open, chosen here:
- the window: the thesis names the leakage of a finite record but no window; a
  rectangular window puts the centroid of a 5 Hz sine anywhere between 4.7 and 8.5 Hz
  with the phase (the leakage tails, weighted by f, pull it up), a Hann window at 5.0 Hz,
  so the segment is Hann-weighted (periodic Hann, scipy.signal.get_window('hann'));
- still hand: a device at rest has no trajectory spectrum, only sensor noise, whose
  centroid is high; each axis' centroid is therefore weighted by its share of power above
  a floor, f_bar_j * a_j^2 / (a_j^2 + a_floor^2), a_j the RMS acceleration over the window,
  so that noise of RMS well below ``a_floor`` reads as a slow motion (f_bar -> 0).

Cost: the controller needs the centroids at every sample. The spectrum is kept by a
sliding DFT (each new sample updates every bin of the rectangular-window DFT of the
segment in O(n_p): X_m <- (X_m + x_new - x_oldest) e^{+j 2 pi m / n_p}), the Hann window is
applied in the frequency domain (periodic Hann: X_h,m = X_m/2 - (X_{m-1} + X_{m+1})/4, exact),
and the moments of 4.70 come from X_h: one compiled pass for the three axes, instead of an FFT of
n_p points per axis. The recursion's round-off is cleared by a fresh FFT of the segment once per
n_p samples (NumPy's, from the compiled code in object mode).
The bins and twiddles are held as their real and imaginary parts in separate rows
(X: (3, 2, n_p/2 + 1), tw: (2, n_p/2 + 1)): the sliding step then compiles to vector
arithmetic on plain floats (1.4 us for n_p = 1024 against 4.1 us on complex numbers), with
the same operations on each part as the complex product.
:meth:`centroids` computes the same numbers from a fresh FFT (the reference the tests
compare against).
"""
from __future__ import annotations

import numba
import numpy as np

from haptic_sim.engine.jit import njit


@njit
def _push(buf, k, n_p, a, X, tw, slide):
    """Write sample a (3) at k and k + n_p of the doubled buffer and, if slide, take the
    sliding-DFT step X_m <- (X_m + x_new - x_oldest) tw_m for the three axes (X: the bins'
    real and imaginary parts, tw: the twiddles')."""
    tw_re, tw_im = tw[0], tw[1]
    for j in range(X.shape[0]):
        d = a[j] - buf[j, k]  # the newest sample replaces the oldest
        buf[j, k] = a[j]
        buf[j, k + n_p] = a[j]
        if slide:
            x_re, x_im = X[j, 0], X[j, 1]
            for m in range(x_re.shape[0]):
                re, im = x_re[m] + d, x_im[m]
                x_re[m] = re * tw_re[m] - im * tw_im[m]
                x_im[m] = re * tw_im[m] + im * tw_re[m]


@njit(nogil=False)  # not nogil: the object-mode FFT takes the GIL
def push(buf, k, a, X, tw):
    """Append the sample a (3) to the doubled buffer buf (3, 2 n_p) at k[0], advance k[0] and
    slide the DFT bins X; once per window (k[0] back to 0) a fresh DFT of the segment instead
    of the step clears the recursion's round-off. (k[0], an integer, is held as a float64:
    the spectrum's arrays are all float64, to share one buffer with a compiled caller's.)"""
    n_p = buf.shape[1] // 2
    i = int(k[0])
    k[0] = (i + 1) % n_p
    _push(buf, i, n_p, a, X, tw, k[0] != 0)
    if k[0] == 0:
        with numba.objmode():
            _set_bins(X, np.fft.rfft(buf[:, :n_p], axis=1))


def _set_bins(X, bins) -> None:
    """X (3, 2, n_p/2 + 1) <- the real and imaginary parts of the complex bins (3, n_p/2 + 1)."""
    X[:, 0] = bins.real
    X[:, 1] = bins.imag


@njit
def spectrum_centroids(X, f, n_p, a_floor, ms_scale, out):
    """f_bar_j of eq. 4.70 into out (3) from the rectangular-window DFT bins X (3, 2, n_p/2 + 1:
    real and imaginary parts) of the segment: Hann-weighted bins X_h (periodic Hann in the
    frequency domain, with X_-1 = conj X_1 and X_{n_p/2+1} = conj X_{n_p/2-1} for a real
    signal), PSD ~ |X_h|^2 over bins 0 .. n_p/2 - 1 (the scale cancels in the ratio), and the
    power floor with the mean square of the Hann-weighted segment by Parseval.

    The sums run in bin order on |4 X_h|^2 (:func:`_hann_power16`) instead of |X_h|^2, and the
    mean square's sum (the inner bins counted twice) on half its terms doubled at the end: a
    factor that is a power of 2 changes no rounding (so the numbers are those of the sums of
    |X_h|^2, for every power above 1e-300), cancels in f_bar and is divided out of the mean
    square; each bin costs 13 operations instead of 16. The two end bins, whose outer
    neighbour is a conjugate, are taken out of the loop (so the loop has no branch)."""
    half = n_p // 2
    for j in range(X.shape[0]):
        re, im = X[j, 0], X[j, 1]
        # bin 0: X_-1 + X_1 = conj X_1 + X_1
        pw = _hann_power16(re[0], im[0], re[1] + re[1], im[1] - im[1])
        num = f[0] * pw
        den = pw
        total_half = 0.5 * pw  # half the mean square's sum: bin 0 once, the inner bins twice
        for m in range(1, half):
            pw = _hann_power16(re[m], im[m], re[m - 1] + re[m + 1], im[m - 1] + im[m + 1])
            num += f[m] * pw
            den += pw
            total_half += pw
        # bin n_p/2, in the mean square only: X_{n_p/2-1} + X_{n_p/2+1} = X_{n_p/2-1} + conj X_{n_p/2-1}
        total = (total_half + total_half) + _hann_power16(re[half], im[half], re[half - 1] + re[half - 1],
                                                          im[half - 1] - im[half - 1])
        if den <= 0.0:
            out[j] = 0.0
            continue
        fbar = num / den
        if a_floor > 0.0:
            ms = total / 16.0 / n_p * ms_scale  # sum_n (w_n x_n)^2 = sum over all bins |X_h|^2 / n_p
            fbar *= ms / (ms + a_floor * a_floor)
        out[j] = fbar


@njit
def _hann_power16(re, im, nb_re, nb_im):
    """|4 X_h|^2 = 16 |X_h|^2 of one bin, 4 X_h = 2 X - (X_lo + X_hi), from the bin's parts
    (re, im) and those of its two neighbours' sum (nb_re, nb_im)."""
    g_re = (re + re) - nb_re
    g_im = (im + im) - nb_im
    return g_re * g_re + g_im * g_im


class AccelerationSpectrum:
    """Sliding window of n_p samples of a 3-axis signal and its PSD centroids (eq. 4.67-4.70).

    ``push(a)`` adds one sample (and slides the DFT); ``update()`` returns f_bar_j [Hz] for the
    last n_p samples from the sliding DFT (the controller's way, every sample),
    ``centroids()`` the same from a fresh FFT (the window starts full of zeros). Preallocated.
    """

    def __init__(self, n_p: int, Tc: float, a_floor: float = 0.0):
        if n_p < 4 or n_p % 2:
            raise ValueError(f"n_p must be even and >= 4, got {n_p}")
        self.n_p, self.Tc, self.a_floor = int(n_p), float(Tc), float(a_floor)
        self.delta_f = 1.0 / (self.n_p * self.Tc)  # eq. 4.68
        self.f_max = 0.5 / self.Tc  # eq. 4.67
        self.f = np.arange(self.n_p // 2) * self.delta_f  # f_i, i = 1 .. n_p/2
        self.window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(self.n_p) / self.n_p)  # periodic Hann
        self._scale = 1.0 / (self.n_p * float(self.window @ self.window) * self.delta_f)
        # each sample is written twice, at k and k + n_p, so that _buf[:, k+1 : k+1+n_p] is
        # always the window in time order without a copy
        self._buf = np.zeros((3, 2 * self.n_p))
        self._k = np.zeros(1)  # where the next sample goes (an integer)
        self._fbar = np.zeros(3)
        self.ms_scale = 1.0 / float(self.window @ self.window)
        # sliding DFT: the bins 0 .. n_p/2 of the segment (rectangular window), their twiddles
        # e^{+j 2 pi m / n_p}, each as (real parts, imaginary parts)
        self._X = np.zeros((3, 2, self.n_p // 2 + 1))
        tw = np.exp(2j * np.pi * np.arange(self.n_p // 2 + 1) / self.n_p)
        self._tw = np.stack([tw.real, tw.imag])
        self._f_ext = np.append(self.f, 0.0)  # f of bins 0 .. n_p/2 (the Nyquist bin is not counted)

    def reset(self) -> None:
        self._buf[:] = 0.0
        self._k[0] = 0
        self._fbar[:] = 0.0
        self._X[:] = 0.0

    def push(self, a) -> None:
        """Append the sample a = (a_x, a_y, a_z) [m/s^2] and slide the DFT of the segment (:func:`push`)."""
        push(self._buf, self._k, np.asarray(a, dtype=float), self._X, self._tw)

    def bind(self, buf, k, X, tw, f_ext) -> None:
        """Keep the spectrum's arrays in buf, k, X, tw, f_ext from now on (float64 arrays of
        the shapes of :attr:`arrays`, e.g. views of a compiled caller's state); their values
        are copied over."""
        for new, old in zip((buf, k, X, tw, f_ext), self.arrays):
            new[...] = old
        self._buf, self._k, self._X, self._tw, self._f_ext = buf, k, X, tw, f_ext

    @property
    def arrays(self) -> tuple:
        """(buf, k, X, tw, f_ext): the buffer, the next index, the DFT bins and twiddles (real
        and imaginary parts), the bins' frequencies (for a compiled caller: :func:`push`,
        :func:`spectrum_centroids`)."""
        return self._buf, self._k, self._X, self._tw, self._f_ext

    def segment(self) -> np.ndarray:
        """The last n_p samples, oldest first, (3, n_p) (a view)."""
        k = int(self._k[0])
        return self._buf[:, k: k + self.n_p]

    def psd(self) -> np.ndarray:
        """PSD_j(f_i) = A*(f_i) A(f_i) / Delta f (eq. 4.69), (3, n_p/2) in (m/s^2)^2/Hz, with A
        the DFT of the Hann-weighted segment over sqrt(n_p sum(w^2)): then sum_i PSD_i Delta f
        over all n_p bins is the (window-weighted) mean square of the segment (Parseval)."""
        X = np.fft.rfft(self.segment() * self.window, axis=1)[:, : self.n_p // 2]
        return (X.real**2 + X.imag**2) * self._scale

    def update(self) -> np.ndarray:
        """f_bar_j (eq. 4.70) for j = x, y, z [Hz] from the sliding DFT (the controller's way,
        every sample); an array owned by the spectrum, overwritten by the next call."""
        spectrum_centroids(self._X, self._f_ext, self.n_p, self.a_floor, self.ms_scale, self._fbar)
        return self._fbar

    def centroids(self) -> np.ndarray:
        """f_bar_j (eq. 4.70) for j = x, y, z [Hz] from a fresh FFT of the segment (the same
        numbers as :meth:`update` but for the sliding DFT's round-off)."""
        X = np.empty_like(self._X)
        _set_bins(X, np.fft.rfft(self.segment(), axis=1))
        spectrum_centroids(X, self._f_ext, self.n_p, self.a_floor, self.ms_scale, self._fbar)
        return self._fbar
