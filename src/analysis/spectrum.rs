//! Single-sided amplitude spectra of uniformly sampled series, in physical units.
//!
//! The series may have any length: the transform is a complex FFT of exactly the samples
//! given (mixed radix, or Bluestein's algorithm for a prime length), with no resampling and
//! no zero padding, so the frequency resolution is `df = 1 / (N dt)` in Hz.
//!
//! Amplitudes are amplitude-corrected: every bin is divided by the coherent gain of the
//! window, `sum(w) / N`, so that a sinusoid `A sin(2 pi f t)` whose frequency falls on a bin
//! shows `A` in that bin, whatever the window. Off a bin the window's scalloping lowers the
//! bin value; [`Spectrum::peak`] interpolates the frequency and corrects the amplitude with
//! the window's known response ([`Window::response`]).

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Pascals per bar.
pub const PA_PER_BAR: f64 = 1e5;

/// A pressure [Pa] in bar.
pub fn pa_to_bar(p: f64) -> f64 {
    p / PA_PER_BAR
}

/// A pressure [bar] in Pa.
pub fn bar_to_pa(p: f64) -> f64 {
    p * PA_PER_BAR
}

/// A uniformly sampled series: `values[i]` is the value at `t0 + i dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Time of the first sample [s].
    pub t0: f64,
    /// Sampling interval [s].
    pub dt: f64,
    pub values: Vec<f64>,
}

impl Series {
    pub fn new(t0: f64, dt: f64, values: Vec<f64>) -> Self {
        Series { t0, dt, values }
    }

    /// `n` samples of `f(t)` at `t = t0 + i dt`.
    pub fn from_fn(t0: f64, dt: f64, n: usize, f: impl Fn(f64) -> f64) -> Self {
        let values = (0..n).map(|i| f(t0 + i as f64 * dt)).collect();
        Series { t0, dt, values }
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Time of sample `i` [s].
    pub fn time(&self, i: usize) -> f64 {
        self.t0 + i as f64 * self.dt
    }

    /// Length of the record, `N dt` [s].
    pub fn duration(&self) -> f64 {
        self.values.len() as f64 * self.dt
    }

    /// The same series without the samples before `t0 + skip` (the start-up transient).
    pub fn skip(&self, skip: f64) -> Series {
        let first = first_sample_after(skip, self.dt).min(self.values.len());
        Series {
            t0: self.time(first),
            dt: self.dt,
            values: self.values[first..].to_vec(),
        }
    }
}

/// Index of the first sample at or after `skip` seconds from the start (a sample that
/// lies within 1e-9 dt of `skip` counts as at it).
fn first_sample_after(skip: f64, dt: f64) -> usize {
    if skip <= 0.0 {
        0
    } else {
        (skip / dt - 1e-9).ceil() as usize
    }
}

/// The data windows. Each is a cosine sum `w[n] = sum_m (-1)^m c_m cos(2 pi m n / N)`,
/// `n = 0 .. N-1`, in its periodic (DFT-even) form, which is the right one for spectral
/// analysis: its DFT has exact zeros `M` bins either side of a line for an `M + 1` term sum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Window {
    /// No window: exact for bin-centred lines, -13 dB sidelobes and 36 % scalloping off-bin.
    Rectangular,
    /// Hann, `0.5 - 0.5 cos`: -31 dB sidelobes falling as 1/f^3, 15 % scalloping; best for
    /// the frequency of a line (the three-bin interpolation is exact for its response).
    Hann,
    /// The flat-top window HFT95 of Heinzel, Ruediger and Schilling (2002, "Spectrum and
    /// spectral density estimation by the DFT", table of flat-top windows): -95 dB
    /// sidelobes, a main lobe of +-5 bins and a scalloping loss below 0.0044 dB (0.05 %), so
    /// a bin value is the amplitude of a line to 0.05 % wherever the line falls.
    FlatTop,
}

impl Window {
    pub const ALL: [Window; 3] = [Window::Rectangular, Window::Hann, Window::FlatTop];

    pub fn name(self) -> &'static str {
        match self {
            Window::Rectangular => "rect",
            Window::Hann => "hann",
            Window::FlatTop => "flattop",
        }
    }

    /// The coefficients `c_m` of the cosine sum, with the signs alternating as in
    /// `w = c_0 - c_1 cos(z) + c_2 cos(2z) - ...`.
    pub fn coefficients(self) -> &'static [f64] {
        match self {
            Window::Rectangular => &[1.0],
            Window::Hann => &[0.5, 0.5],
            Window::FlatTop => &[1.0, 1.9383379, 1.3045202, 0.4028270, 0.0350665],
        }
    }

    /// The window's `n` samples.
    pub fn samples(self, n: usize) -> Vec<f64> {
        let c = self.coefficients();
        (0..n)
            .map(|i| {
                let z = 2.0 * PI * i as f64 / n as f64;
                c.iter()
                    .enumerate()
                    .map(|(m, cm)| {
                        let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
                        sign * cm * (m as f64 * z).cos()
                    })
                    .sum()
            })
            .collect()
    }

    /// Half the width of the main lobe in bins: the distance to its first zero.
    pub fn main_lobe_half_width(self) -> usize {
        self.coefficients().len()
    }

    /// The window's DFT response to a unit complex exponential that lies `nu` bins from the
    /// bin evaluated, for a record of `n` samples, normalised to 1 at `nu = 0`:
    /// `W(nu) = sum_m (-1)^m (c_m / 2) (D(nu - m) + D(nu + m)) / (c_0 n)` (both halves of
    /// the `m = 0` term together being `c_0 D(nu)`), with the Dirichlet kernel
    /// `D(x) = sum_k exp(-j 2 pi x k / n) = exp(-j pi x (n-1)/n) sin(pi x) / sin(pi x / n)`.
    /// This is exact for a finite record, not an asymptotic form.
    pub fn response(self, nu: f64, n: usize) -> Complex<f64> {
        let c = self.coefficients();
        let mut w = Complex::new(c[0], 0.0) * dirichlet(nu, n);
        for (m, cm) in c.iter().enumerate().skip(1) {
            let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
            let m = m as f64;
            w += (dirichlet(nu - m, n) + dirichlet(nu + m, n)) * (0.5 * sign * cm);
        }
        w / (c[0] * n as f64)
    }

    /// `|response(nu, n)|`.
    pub fn gain(self, nu: f64, n: usize) -> f64 {
        self.response(nu, n).norm()
    }
}

/// `sum_{k=0}^{n-1} exp(-j 2 pi x k / n)`.
fn dirichlet(x: f64, n: usize) -> Complex<f64> {
    let nf = n as f64;
    let s = (PI * x / nf).sin();
    let magnitude = if s.abs() < 1e-12 {
        // x is a multiple of n: every term is 1 (or the alternating limit for odd multiples).
        let q = (x / nf).round();
        nf * if (q as i64 * (n as i64 - 1)) % 2 == 0 {
            1.0
        } else {
            -1.0
        }
    } else {
        (PI * x).sin() / s
    };
    Complex::from_polar(1.0, -PI * x * (nf - 1.0) / nf) * magnitude
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Window {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "rect" | "rectangular" | "none" => Ok(Window::Rectangular),
            "hann" | "hanning" => Ok(Window::Hann),
            "flattop" | "flat-top" | "flat_top" | "hft95" => Ok(Window::FlatTop),
            _ => Err(format!(
                "unknown window '{s}' (expected flattop, hann or rect)"
            )),
        }
    }
}

/// How a spectrum is taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumOptions {
    pub window: Window,
    /// Subtract the mean of the analysed samples before windowing, so that the mean
    /// pressure (tens of bar) does not leak into the low-frequency bins.
    pub remove_mean: bool,
    /// Start-up transient to drop from the start of the series [s].
    pub skip: f64,
}

impl Default for SpectrumOptions {
    /// Flat-top window, mean removed, nothing skipped.
    fn default() -> Self {
        SpectrumOptions {
            window: Window::FlatTop,
            remove_mean: true,
            skip: 0.0,
        }
    }
}

/// Why no spectrum could be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    #[error("the sampling interval must be positive and finite, got {0} s")]
    BadInterval(f64),
    #[error("skipping {skip} s leaves {left} samples of a {duration} s record; at least {needed} are needed")]
    TooShort {
        skip: f64,
        duration: f64,
        left: usize,
        needed: usize,
    },
    #[error("sample {index} (t = {time} s) is not finite")]
    NotFinite { index: usize, time: f64 },
}

/// A single-sided amplitude spectrum.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Frequency resolution `1 / (N dt)` [Hz]; bin `k` is at `k df`.
    pub df: f64,
    /// Amplitude of bin `k`, `k = 0 ..= N/2`, in the unit of the series (Pa for a pressure).
    /// Bin 0 is the mean (zero when the mean is removed), the others are amplitudes of
    /// sinusoids: `2 |X_k| / sum(w)` (the Nyquist bin of an even N without the factor 2).
    pub amplitude: Vec<f64>,
    pub window: Window,
    /// Number of samples transformed, `N`.
    pub samples: usize,
    /// Mean of the analysed samples (removed or not).
    pub mean: f64,
    /// Time of the first analysed sample [s].
    pub t_start: f64,
}

/// A spectral line: the interpolated frequency and amplitude of a local maximum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Frequency [Hz], interpolated between bins.
    pub frequency: f64,
    /// Amplitude of the sinusoid, corrected for where it falls between bins.
    pub amplitude: f64,
    /// The bin of the local maximum.
    pub bin: usize,
    /// Where the line lies from that bin, in bins (-0.5 .. 0.5).
    pub offset: f64,
}

/// The amplitude spectrum of `series` after dropping `options.skip` seconds.
pub fn amplitude_spectrum(
    series: &Series,
    options: &SpectrumOptions,
) -> Result<Spectrum, SpectrumError> {
    let dt = series.dt;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SpectrumError::BadInterval(dt));
    }
    let first = first_sample_after(options.skip, dt).min(series.len());
    let x = &series.values[first..];
    // The interpolation needs a bin either side of a line's main lobe.
    let needed = 4 * options.window.main_lobe_half_width() + 2;
    if x.len() < needed {
        return Err(SpectrumError::TooShort {
            skip: options.skip,
            duration: series.duration(),
            left: x.len(),
            needed,
        });
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(SpectrumError::NotFinite {
            index: first + i,
            time: series.time(first + i),
        });
    }
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let offset = if options.remove_mean { mean } else { 0.0 };
    let w = options.window.samples(n);
    let sum_w: f64 = w.iter().sum();
    let mut buffer: Vec<Complex<f64>> = x
        .iter()
        .zip(&w)
        .map(|(v, wi)| Complex::new((v - offset) * wi, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buffer);
    let half = n / 2;
    let amplitude = (0..=half)
        .map(|k| {
            let single_sided = if k == 0 || (n.is_multiple_of(2) && k == half) {
                1.0
            } else {
                2.0
            };
            single_sided * buffer[k].norm() / sum_w
        })
        .collect();
    Ok(Spectrum {
        df: 1.0 / (n as f64 * dt),
        amplitude,
        window: options.window,
        samples: n,
        mean,
        t_start: series.time(first),
    })
}

impl Spectrum {
    /// Frequency of bin `k` [Hz].
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 * self.df
    }

    /// The frequency of every bin [Hz].
    pub fn frequencies(&self) -> Vec<f64> {
        (0..self.amplitude.len())
            .map(|k| self.frequency(k))
            .collect()
    }

    /// The amplitudes in bar, for a pressure spectrum in Pa.
    pub fn amplitude_bar(&self) -> Vec<f64> {
        self.amplitude.iter().map(|&a| pa_to_bar(a)).collect()
    }

    /// Half the sampling rate [Hz].
    pub fn nyquist(&self) -> f64 {
        0.5 * self.samples as f64 * self.df
    }

    /// The line whose maximum is bin `k` (which must have a neighbour on each side), with
    /// its frequency and amplitude interpolated from bins `k-1, k, k+1`.
    ///
    /// The offset `d` of the line from bin `k` solves `|W(1 - d)| / |W(d)| = A_{k+1} / A_k`
    /// (or the mirror image towards `k-1`, whichever neighbour is larger), with `W` the
    /// window's exact response ([`Window::response`]), by bisection on `[0, 0.5]`, where the
    /// ratio rises monotonically from `|W(1)|` to 1. The amplitude is then `A_k / |W(d)|`.
    /// For the Hann window this is the classical exact three-bin estimator; for all three
    /// windows it is exact for one sinusoid apart from the leakage of its negative-frequency
    /// image and of other lines.
    pub fn peak(&self, k: usize) -> Peak {
        let a = &self.amplitude;
        assert!(
            k >= 1 && k + 1 < a.len(),
            "bin {k} has no neighbour on each side"
        );
        let (side, neighbour) = if a[k + 1] >= a[k - 1] {
            (1.0, a[k + 1])
        } else {
            (-1.0, a[k - 1])
        };
        let n = self.samples;
        let window = self.window;
        let ratio = if a[k] > 0.0 { neighbour / a[k] } else { 0.0 };
        let f = |d: f64| window.gain(1.0 - d, n) / window.gain(d, n);
        let d = if ratio <= f(0.0) {
            0.0
        } else if ratio >= 1.0 {
            0.5
        } else {
            let (mut lo, mut hi) = (0.0, 0.5);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if f(mid) < ratio {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        let offset = side * d;
        Peak {
            frequency: (k as f64 + offset) * self.df,
            amplitude: a[k] / window.gain(d, n),
            bin: k,
            offset,
        }
    }

    /// The strongest line within one main lobe of `f` [Hz], if `f` is inside the spectrum.
    pub fn peak_near(&self, f: f64) -> Option<Peak> {
        let h = self.window.main_lobe_half_width() as isize;
        let centre = (f / self.df).round() as isize;
        let lo = (centre - h).max(1) as usize;
        let hi = ((centre + h) as usize).min(self.amplitude.len().checked_sub(2)?);
        if lo > hi {
            return None;
        }
        let k = (lo..=hi).max_by(|&i, &j| self.amplitude[i].total_cmp(&self.amplitude[j]))?;
        Some(self.peak(k))
    }

    /// Every line whose interpolated amplitude is at least `threshold`, in order of
    /// frequency. A line is a bin that is the largest within one main-lobe half-width on
    /// each side (ties go to the lower bin), so the lobe of one line yields one peak; the
    /// first main lobe above 0 Hz, where the removed mean and slow drifts leak, and the
    /// last bin are not searched.
    pub fn peaks(&self, threshold: f64) -> Vec<Peak> {
        let a = &self.amplitude;
        let h = self.window.main_lobe_half_width();
        let mut found = Vec::new();
        if a.len() < 2 * h + 3 {
            return found;
        }
        for k in (h + 1)..(a.len() - 1) {
            let lo = k.saturating_sub(h);
            let hi = (k + h).min(a.len() - 1);
            let is_max = (lo..k).all(|j| a[j] < a[k]) && ((k + 1)..=hi).all(|j| a[j] <= a[k]);
            if is_max && a[k] > 0.0 {
                let p = self.peak(k);
                if p.amplitude >= threshold {
                    found.push(p);
                }
            }
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(n: usize, dt: f64, f: f64, amplitude: f64, phase: f64, mean: f64) -> Series {
        Series::from_fn(0.0, dt, n, |t| {
            mean + amplitude * (2.0 * PI * f * t + phase).sin()
        })
    }

    fn options(window: Window) -> SpectrumOptions {
        SpectrumOptions {
            window,
            ..Default::default()
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn bin_centred_sinusoid_has_its_amplitude_to_1e_9_with_every_window() {
        // 1 s at 10 kHz: df = 1 Hz, 60 Hz on bin 60; a 22 bar mean as in p2.
        let s = sine(10_000, 1e-4, 60.0, 1234.5, 0.7, 2.19e6);
        for window in Window::ALL {
            let sp = amplitude_spectrum(&s, &options(window)).unwrap();
            assert!((sp.df - 1.0).abs() < 1e-12);
            assert!(
                rel(sp.amplitude[60], 1234.5) < 1e-9,
                "{window}: bin 60 = {}",
                sp.amplitude[60]
            );
            let p = sp.peak(60);
            assert!(rel(p.amplitude, 1234.5) < 1e-9, "{window}: {p:?}");
            assert!((p.frequency - 60.0).abs() < 1e-6, "{window}: {p:?}");
        }
        // Rectangular: nothing leaks into the other bins.
        let sp = amplitude_spectrum(&s, &options(Window::Rectangular)).unwrap();
        for (k, a) in sp.amplitude.iter().enumerate() {
            if k != 60 {
                assert!(*a < 1e-9 * 1234.5, "bin {k}: {a}");
            }
        }
    }

    #[test]
    fn bar_helpers_convert_a_spectrum() {
        let s = sine(1000, 1e-3, 50.0, 2.5e4, 0.0, 0.0);
        let sp = amplitude_spectrum(&s, &options(Window::Rectangular)).unwrap();
        assert!(rel(sp.amplitude_bar()[50], 0.25) < 1e-9);
        assert!(rel(bar_to_pa(pa_to_bar(123.0)), 123.0) < 1e-15);
    }

    #[test]
    fn off_bin_sinusoid_with_flat_top_window_within_0_1_percent() {
        let n = 10_000;
        for d in [0.1, 0.25, 0.37, 0.5] {
            let f = 241.0 + d;
            let sp = amplitude_spectrum(
                &sine(n, 1e-4, f, 1000.0, 0.3, 0.0),
                &options(Window::FlatTop),
            )
            .unwrap();
            // The raw bin value, thanks to the window's flatness alone.
            let k = 241;
            let raw = sp.amplitude[k].max(sp.amplitude[k + 1]);
            assert!(rel(raw, 1000.0) < 1e-3, "d = {d}: raw {raw}");
            // With the interpolation and the window's known response.
            let p = sp.peak_near(f).unwrap();
            assert!(rel(p.amplitude, 1000.0) < 1e-5, "d = {d}: {p:?}");
            assert!((p.frequency - f).abs() < 0.01 * sp.df, "d = {d}: {p:?}");
        }
    }

    #[test]
    fn scalloping_without_correction_is_what_makes_the_flat_top_necessary() {
        // Half a bin off, the Hann bin value is 15 % low: the correction in `peak` fixes it.
        let sp = amplitude_spectrum(
            &sine(10_000, 1e-4, 100.5, 1.0, 0.0, 0.0),
            &options(Window::Hann),
        )
        .unwrap();
        assert!(
            (sp.amplitude[100] - 0.8488).abs() < 2e-3,
            "{}",
            sp.amplitude[100]
        );
        assert!(rel(sp.peak_near(100.5).unwrap().amplitude, 1.0) < 1e-4);
    }

    #[test]
    fn off_bin_peak_frequency_with_hann_within_0_05_bin() {
        let (n, dt) = (8192, 1.0 / 8192.0); // df = 1 Hz
        for d in [-0.43, -0.2, 0.05, 0.31, 0.49] {
            let f = 60.0 + d;
            let sp = amplitude_spectrum(&sine(n, dt, f, 500.0, 1.1, 10.0), &options(Window::Hann))
                .unwrap();
            let p = sp.peak_near(f).unwrap();
            let error_bins = (p.frequency - f).abs() / sp.df;
            // The estimator is exact for the Hann response; what remains is the leakage of
            // the image at -f, 120 bins away.
            assert!(error_bins < 0.05, "d = {d}: {error_bins} bin");
            assert!(error_bins < 1e-3, "d = {d}: {error_bins} bin");
            assert!(rel(p.amplitude, 500.0) < 1e-3, "d = {d}: {p:?}");
        }
    }

    #[test]
    fn prime_length_9973_works() {
        let (n, dt) = (9973, 1e-4);
        let df = 1.0 / (n as f64 * dt);
        // Bin-centred, rectangular: exact.
        let s = sine(n, dt, 60.0 * df, 321.0, 0.2, 5.0);
        let sp = amplitude_spectrum(&s, &options(Window::Rectangular)).unwrap();
        assert_eq!(sp.amplitude.len(), n / 2 + 1);
        assert!(rel(sp.amplitude[60], 321.0) < 1e-9);
        // Off-bin, flat-top.
        let f = 241.6667;
        let sp = amplitude_spectrum(&sine(n, dt, f, 321.0, 0.2, 5.0), &options(Window::FlatTop))
            .unwrap();
        let p = sp.peak_near(f).unwrap();
        assert!(rel(p.amplitude, 321.0) < 1e-3);
        assert!((p.frequency - f).abs() < 0.05 * df);
        // The Nyquist bin of an odd length is an ordinary bin.
        assert!((sp.nyquist() - 0.5 / dt).abs() < 1e-9);
    }

    #[test]
    fn even_length_nyquist_and_dc_bins_are_not_doubled() {
        let n = 64;
        let s = Series::from_fn(0.0, 1.0, n, |t| 2.0 + 3.0 * (PI * t).cos());
        let sp = amplitude_spectrum(
            &s,
            &SpectrumOptions {
                window: Window::Rectangular,
                remove_mean: false,
                skip: 0.0,
            },
        )
        .unwrap();
        assert!(rel(sp.amplitude[0], 2.0) < 1e-12);
        assert!(rel(sp.amplitude[32], 3.0) < 1e-12);
    }

    #[test]
    fn mean_removal_empties_the_dc_bin() {
        let s = sine(1000, 1e-3, 50.0, 1.0, 0.0, 2.19e6);
        let kept = amplitude_spectrum(
            &s,
            &SpectrumOptions {
                window: Window::Rectangular,
                remove_mean: false,
                skip: 0.0,
            },
        )
        .unwrap();
        assert!(rel(kept.amplitude[0], 2.19e6) < 1e-12);
        let removed = amplitude_spectrum(&s, &options(Window::Rectangular)).unwrap();
        assert!(removed.amplitude[0] < 1e-6);
        assert!(rel(removed.mean, 2.19e6) < 1e-12);
    }

    #[test]
    fn skip_drops_the_start_up_transient() {
        // 0.5 s of a decaying start-up, then 1 s of a clean 60 Hz sinusoid.
        let s = Series::from_fn(0.0, 1e-4, 15_000, |t| {
            let clean = 800.0 * (2.0 * PI * 60.0 * t).sin();
            if t < 0.5 - 1e-12 {
                clean + 5e4 * (-t / 0.05).exp()
            } else {
                clean
            }
        });
        let opts = SpectrumOptions {
            window: Window::Rectangular,
            remove_mean: true,
            skip: 0.5,
        };
        let sp = amplitude_spectrum(&s, &opts).unwrap();
        assert_eq!(sp.samples, 10_000);
        assert!((sp.t_start - 0.5).abs() < 1e-12);
        assert!(rel(sp.amplitude[60], 800.0) < 1e-9);
        // Without the skip the transient spoils the line.
        let spoiled = amplitude_spectrum(&s, &SpectrumOptions { skip: 0.0, ..opts }).unwrap();
        assert!(rel(spoiled.peak_near(60.0).unwrap().amplitude, 800.0) > 1e-3);
        assert_eq!(s.skip(0.5).len(), 10_000);
    }

    #[test]
    fn window_response_is_the_exact_dft_of_a_windowed_exponential() {
        let n = 101;
        for window in Window::ALL {
            let w = window.samples(n);
            let sum_w: f64 = w.iter().sum();
            for nu in [0.0, 0.3, 1.0, 2.7, -4.2, 7.5] {
                let direct: Complex<f64> = w
                    .iter()
                    .enumerate()
                    .map(|(k, wk)| Complex::from_polar(*wk, -2.0 * PI * nu * k as f64 / n as f64))
                    .sum::<Complex<f64>>()
                    / sum_w;
                let r = window.response(nu, n);
                assert!(
                    (direct - r).norm() < 1e-12,
                    "{window} nu = {nu}: {direct} vs {r}"
                );
            }
            // The main lobe ends where the text says.
            let h = window.main_lobe_half_width() as f64;
            assert!(window.gain(h, n) < 1e-12, "{window}");
        }
    }

    #[test]
    fn flat_top_scalloping_is_below_0_05_percent() {
        let worst = (0..=50)
            .map(|i| 1.0 - Window::FlatTop.gain(i as f64 / 100.0, 100_000))
            .fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(worst < 5.1e-4, "{worst}");
        assert!(worst > 1e-5, "{worst}");
    }

    #[test]
    fn peaks_finds_each_line_once_above_the_threshold() {
        let s = Series::from_fn(0.0, 1e-4, 20_000, |t| {
            1000.0 * (2.0 * PI * 60.0 * t).sin()
                + 100.0 * (2.0 * PI * 241.67 * t).sin()
                + 5.0 * (2.0 * PI * 333.0 * t).sin()
        });
        for window in [Window::Hann, Window::FlatTop] {
            let sp = amplitude_spectrum(&s, &options(window)).unwrap();
            let p = sp.peaks(10.0);
            assert_eq!(p.len(), 2, "{window}: {p:?}");
            assert!((p[0].frequency - 60.0).abs() < 0.01 && (p[1].frequency - 241.67).abs() < 0.01);
            assert_eq!(sp.peaks(1.0).len(), 3, "{window}");
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let s = sine(100, 1e-3, 50.0, 1.0, 0.0, 0.0);
        assert!(matches!(
            amplitude_spectrum(
                &s,
                &SpectrumOptions {
                    skip: 0.095,
                    ..Default::default()
                }
            ),
            Err(SpectrumError::TooShort { left: 5, .. })
        ));
        assert!(matches!(
            amplitude_spectrum(&Series::new(0.0, 0.0, vec![0.0; 100]), &Default::default()),
            Err(SpectrumError::BadInterval(_))
        ));
        let mut v = s.values.clone();
        v[42] = f64::NAN;
        assert!(matches!(
            amplitude_spectrum(&Series::new(0.0, 1e-3, v), &Default::default()),
            Err(SpectrumError::NotFinite { index: 42, .. })
        ));
        assert!("flattop".parse::<Window>().is_ok() && "blackman".parse::<Window>().is_err());
    }
}
