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
"""
from __future__ import annotations

import numpy as np
import scipy.fft as sfft


class AccelerationSpectrum:
    """Sliding window of n_p samples of a 3-axis signal and its PSD centroids (eq. 4.67-4.70).

    ``push(a)`` adds one sample; ``centroids()`` returns f_bar_j [Hz] for the last n_p samples
    (the window starts full of zeros), ``update()`` refreshes one axis per call (the
    controller's way: one real FFT of n_p points per sample). Preallocated.
    """

    def __init__(self, n_p: int = 512, Tc: float = 1e-3, a_floor: float = 0.0):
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
        self._seg = np.zeros(self.n_p)
        self._k = 0
        self._axis = 0
        self._fbar = np.zeros(3)
        # (f_i, 1) for the re and im parts of bins i = 1 .. n_p/2, 0 for the Nyquist bin
        self._f1 = np.zeros((self.n_p + 2, 2))
        self._f1[: self.n_p, 0] = np.repeat(self.f, 2)
        self._f1[: self.n_p, 1] = 1.0
        self._pow = np.zeros(self.n_p + 2)
        self._ms_scale = 1.0 / float(self.window @ self.window)

    def reset(self) -> None:
        self._buf[:] = 0.0
        self._k = 0
        self._axis = 0
        self._fbar[:] = 0.0

    def push(self, a) -> None:
        """Append the sample a = (a_x, a_y, a_z) [m/s^2]."""
        k = self._k
        self._buf[:, k] = a
        self._buf[:, k + self.n_p] = a
        self._k = (k + 1) % self.n_p

    def segment(self) -> np.ndarray:
        """The last n_p samples, oldest first, (3, n_p) (a view)."""
        k = self._k
        return self._buf[:, k: k + self.n_p]

    def psd(self) -> np.ndarray:
        """PSD_j(f_i) = A*(f_i) A(f_i) / Delta f (eq. 4.69), (3, n_p/2) in (m/s^2)^2/Hz, with A
        the DFT of the Hann-weighted segment over sqrt(n_p sum(w^2)): then sum_i PSD_i Delta f
        over all n_p bins is the (window-weighted) mean square of the segment (Parseval)."""
        X = sfft.rfft(self.segment() * self.window, axis=1)[:, : self.n_p // 2]
        return (X.real**2 + X.imag**2) * self._scale

    def centroid(self, j: int) -> float:
        """f_bar_j (eq. 4.70) of axis j (0, 1, 2 = x, y, z) [Hz], with the power floor of the
        module note: sum_i f_i PSD_i / sum_i PSD_i from one real FFT of the segment."""
        k = self._k
        seg = np.multiply(self._buf[j, k: k + self.n_p], self.window, out=self._seg)
        V = sfft.rfft(seg).view(float)  # (re, im) pairs of bins 0 .. n_p/2
        np.multiply(V, V, out=self._pow)
        num, den = (self._pow @ self._f1).tolist()  # (sum f_i PSD_i, sum PSD_i): the scale cancels
        if den <= 0.0:
            return 0.0
        fbar = num / den
        if self.a_floor > 0.0:
            ms = float(seg @ seg) * self._ms_scale  # a_j^2 of the Hann-weighted segment
            fbar *= ms / (ms + self.a_floor**2)
        return fbar

    def update(self) -> np.ndarray:
        """Refresh the centroid of one axis per call, x, y, z in turn (one FFT per sample
        instead of three; each f_bar_j is at most 3 samples old), and return all three."""
        j = self._axis
        self._fbar[j] = self.centroid(j)
        self._axis = (j + 1) % 3
        return self._fbar

    def centroids(self) -> np.ndarray:
        """f_bar_j (eq. 4.70) for j = x, y, z [Hz], all three now."""
        for j in range(3):
            self._fbar[j] = self.centroid(j)
        return self._fbar
