"""Modal analysis at a trim: poles, eigenvectors, mode names and transmission zeros.

The linearisation is the generated model's exact Jacobian at the trim (dfdu, dfdp with
ijac = 2).  Inputs u = (phi, delta_e) and outputs y = (V = v Ma, gamma = theta - alpha)
follow the paper's Section III; the transmission zeros are the finite generalized
eigenvalues of the Rosenbrock system pencil [[A, B], [C, D]] - s [[I, 0], [0, 0]].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from .trim import Trim, default_equations, trim_report

__all__ = ["Mode", "Modal", "modal", "modal_report", "normalise_eigenvector",
           "transmission_zeros", "STATE_LABELS"]

STATE_LABELS = ("Ma", "alpha", "theta", "Q")
_LN2 = math.log(2.0)


def normalise_eigenvector(v: np.ndarray) -> np.ndarray:
    """Unit 2-norm, phase and sign as in the paper's Table 6 (and MODEL.md).

    The largest-magnitude component is made real (LAPACK's convention for complex
    vectors), then the sign is chosen so that the alpha component has a negative real
    part; when alpha is (numerically) zero, the largest component is made negative.
    """
    v = np.asarray(v, dtype=complex)
    v = v / np.linalg.norm(v)
    k = int(np.argmax(np.abs(v)))
    v = v * (np.conj(v[k]) / abs(v[k]))
    v[k] = v[k].real
    ref = v[1].real if abs(v[1].real) > 1e-12 else v[k].real
    return -v if ref > 0 else v


@dataclass
class Mode:
    """One eigenvalue with its eigenvector and handling qualities.

    name: 'short period' (alpha and Q dominate the eigenvector) or 'phugoid' (Ma and
    theta dominate); damping_ratio = -Re/|lambda|; natural_frequency = |lambda| [rad/s];
    period = 2 pi/|Im| [s] (None for a real eigenvalue); time_to_double / time_to_half =
    ln 2/|Re| [s] for an unstable / stable eigenvalue (the other one is None).
    """

    index: int
    eigenvalue: complex
    eigenvector: np.ndarray
    name: str
    damping_ratio: float
    natural_frequency: float
    period: Optional[float]
    time_to_double: Optional[float]
    time_to_half: Optional[float]

    @property
    def stable(self) -> bool:
        """True when the eigenvalue has a negative real part."""
        return self.eigenvalue.real < 0

    def to_dict(self) -> Dict[str, Any]:
        return {
            "index": self.index, "name": self.name,
            "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
            "eigenvector_re": [float(x) for x in self.eigenvector.real],
            "eigenvector_im": [float(x) for x in self.eigenvector.imag],
            "damping_ratio": self.damping_ratio, "natural_frequency_rad_s": self.natural_frequency,
            "period_s": self.period, "time_to_double_s": self.time_to_double,
            "time_to_half_s": self.time_to_half, "stable": self.stable,
        }


def _mode(index: int, lam: complex, vec: np.ndarray) -> Mode:
    weight = np.abs(vec) ** 2
    name = "short period" if weight[1] + weight[3] > weight[0] + weight[2] else "phugoid"
    mag = abs(lam)
    re, im = lam.real, lam.imag
    return Mode(index=index, eigenvalue=complex(lam), eigenvector=vec, name=name,
                damping_ratio=float(-re / mag) if mag > 0 else float("nan"),
                natural_frequency=float(mag),
                period=float(2 * math.pi / abs(im)) if im != 0 else None,
                time_to_double=float(_LN2 / re) if re > 0 else None,
                time_to_half=float(_LN2 / -re) if re < 0 else None)


def transmission_zeros(A: np.ndarray, B: np.ndarray, C: np.ndarray,
                       D: Optional[np.ndarray] = None) -> np.ndarray:
    """Finite generalized eigenvalues of the Rosenbrock pencil (infinite ones dropped)."""
    n, m = B.shape
    p = C.shape[0]
    D = np.zeros((p, m)) if D is None else D
    M = np.block([[A, B], [C, D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    import scipy.linalg   # imported here: slow, and only the zeros need it
    w = scipy.linalg.eig(M, N, right=False, homogeneous_eigvals=True)
    a, b = w
    finite = np.abs(b) > 1e-10 * np.maximum(np.abs(a), 1.0)
    z = a[finite] / b[finite]
    z = np.real_if_close(z, tol=1e6)
    return np.array(sorted(z, key=lambda s: (-np.real(s), -np.imag(s))))


@dataclass
class Modal:
    """The linear model at a trim and its modal decomposition.

    A: dF/dU (4 x 4); B: dF/d(phi, delta_e) (4 x 2; delta_e column per RADIAN, the
    generated dfdp's per-degree column times 180/pi); C, D: outputs (V [ft/s], gamma [rad]);
    eigenvalues (order: short-period modes, then phugoid, each by decreasing real part,
    positive imaginary part first); eigenvectors (columns, normalised as in the paper);
    modes (one Mode per eigenvalue); zeros: the transmission zeros.
    """

    trim: Trim
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    modes: List[Mode]
    zeros: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def stable(self) -> bool:
        """True when every eigenvalue has a negative real part (open loop)."""
        return bool(np.all(self.eigenvalues.real < 0))

    @property
    def n_unstable(self) -> int:
        """Number of eigenvalues in the right half-plane."""
        return int(np.sum(self.eigenvalues.real > 0))

    @property
    def minimum_phase(self) -> bool:
        """True when no transmission zero lies in the closed right half-plane."""
        return bool(np.all(np.real(self.zeros) < 0))

    def to_dict(self) -> Dict[str, Any]:
        """Every number, JSON-serialisable (complex as [re, im])."""
        zeros = np.asarray(self.zeros, dtype=complex)
        return {
            "trim": self.trim.to_dict(),
            "state_names": list(STATE_LABELS),
            "inputs": ["phi", "delta_e_rad"], "outputs": ["V_ft_s", "gamma_rad"],
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
            "D": self.D.tolist(),
            "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues],
            "modes": [m.to_dict() for m in self.modes],
            "transmission_zeros": [[float(z.real), float(z.imag)] for z in zeros],
            "stable": self.stable, "n_unstable": self.n_unstable,
            "minimum_phase": self.minimum_phase,
        }


def modal(tr: Trim, equations: Any = None) -> Modal:
    """Linearise the model at the trim ``tr`` and decompose it (see `Modal`)."""
    eq = equations or tr.equations or default_equations(tr.params)
    par = np.zeros(36)
    par[0], par[1] = tr.de_deg, tr.phi
    _, A, dfdp = eq.func(tr.state, par, 2)
    B = np.column_stack([dfdp[:, 1], dfdp[:, 0] * (180.0 / math.pi)])
    C = np.array([[tr.params.v, 0.0, 0.0, 0.0], [0.0, -1.0, 1.0, 0.0]])
    D = np.zeros((2, 2))
    lam, vecs = np.linalg.eig(A)
    modes = [_mode(0, complex(l), normalise_eigenvector(vecs[:, j])) for j, l in enumerate(lam)]
    order = sorted(range(len(modes)), key=lambda j: (modes[j].name != "short period",
                                                     -round(modes[j].eigenvalue.real, 12),
                                                     -modes[j].eigenvalue.imag))
    modes = [modes[j] for j in order]
    for i, m in enumerate(modes, start=1):
        m.index = i
    return Modal(trim=tr, A=A, B=B, C=C, D=D,
                 eigenvalues=np.array([m.eigenvalue for m in modes]),
                 eigenvectors=np.column_stack([m.eigenvector for m in modes]),
                 modes=modes, zeros=transmission_zeros(A, B, C, D))


def _c(z: complex, width: int = 7, digits: int = 4) -> str:
    im = round(z.imag, digits) + 0.0  # no "-0.0000i"
    sign = "+" if im >= 0 else "-"
    return f"{z.real:{width}.{digits}f}{sign}{abs(im):.{digits}f}i"


def modal_report(m: Modal) -> str:
    """The eigenvalue, eigenvector, mode and zero tables (the paper's Tables 5-6 and more)."""
    lines = [trim_report(m.trim), "", "Eigenvalues of the linearised system (Table 5)",
             f"  {'':<6}{'eigenvalue':>20}   {'mode':<14}{'(6 significant digits)':>30}"]
    for md in m.modes:
        e = md.eigenvalue
        precise = f"{e.real:.6g}{'+' if e.imag >= 0 else '-'}{abs(e.imag):.6g}i"
        lines.append(f"  l{md.index:<5}{_c(e, 9):>20}   {md.name:<14}{precise:>30}")
    lines += ["", "Eigenvectors (unit 2-norm; Table 6; components in the model's units: "
              "Ma [-], alpha, theta [rad], Q [rad/s])",
              f"  {'state':<7}" + "".join(f"{'l' + str(md.index):>20}" for md in m.modes)]
    for i, s in enumerate(STATE_LABELS):
        lines.append(f"  {s:<7}" + "".join(f"{_c(md.eigenvector[i]):>20}" for md in m.modes))
    lines += ["", "Mode characteristics",
              f"  {'':<5}{'mode':<14}{'zeta':>9}{'wn [rad/s]':>12}{'period [s]':>12}"
              f"{'t_double [s]':>14}{'t_half [s]':>12}"]

    def opt(x: Optional[float]) -> str:
        return f"{x:.4g}" if x is not None else "-"

    for md in m.modes:
        lines.append(f"  l{md.index:<4}{md.name:<14}{md.damping_ratio:>9.4f}"
                     f"{md.natural_frequency:>12.5g}{opt(md.period):>12}"
                     f"{opt(md.time_to_double):>14}{opt(md.time_to_half):>12}")
    lines += ["  ('-': no such time: period only for oscillatory modes, t_double only for "
              "growing ones, t_half only for decaying ones)",
              "", "Transmission zeros, inputs (phi, delta_e), outputs (V, gamma)"]
    zeros = np.asarray(m.zeros, dtype=complex)
    lines += [f"  z{i}  {_c(z, 9)}" for i, z in enumerate(zeros, start=1)] or ["  (none)"]
    verdict = "stable" if m.stable else f"unstable ({m.n_unstable} eigenvalue(s) in the RHP)"
    phase = "minimum phase" if m.minimum_phase else "non-minimum phase (RHP zero)"
    lines += ["", f"  open loop: {verdict}; {phase}"]
    return "\n".join(lines)
