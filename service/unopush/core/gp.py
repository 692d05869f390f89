"""Gaussian-process push models Gamma (u -> g) and Gamma^-1 (g -> u), paper Sec. IV.

Design (see docs/algorithm.md):

* One GP per output column, each with its own ConstantKernel * RBF(ARD) + WhiteKernel. A shared
  kernel across columns lets a pure-noise column (rotation of a round object) wreck the others.
* Features of order one so default-ish kernel bounds work:
  Gamma input ``(cos a, sin a, k_beta * beta)``; Gamma^-1 input ``g`` in (mm, mm, deg).
  Outputs: Gamma ``g`` in (mm, mm, deg), Gamma^-1 ``(cos a, sin a, beta)``; every output column
  is standardised (mean, std of the data set; recomputed on every refit).
* Hyper-parameters are optimised rarely with scikit-learn (``fit(optimise=True)``); ``refit``
  keeps them fixed and only re-solves the Cholesky system (cheap, every push).
* Prediction is a NumPy hot path: one matmul for all columns, squared distances expanded with
  precomputed training norms, no scikit-learn call.
"""

from __future__ import annotations

import copy as _copy
import warnings
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular

from unopush.core.dataset import PushDataset
from unopush.errors import ModelError

FORMAT = "unopush.models/1"
M_TO_MM = 1000.0
RAD_TO_DEG = 180.0 / np.pi


@dataclass(frozen=True)
class ModelConfig:
    """Feature scales and kernel bounds (units noted per field)."""

    beta_feature_scale: float = 5.0  # 1/rad: beta in [-0.2, 0.2] rad -> feature in [-1, 1]
    translation_scale: float = M_TO_MM  # m -> mm: pushes of a few mm give order-one values
    rotation_scale: float = RAD_TO_DEG  # rad -> deg
    length_scale_bounds: tuple[float, float] = (1e-2, 1e3)  # in feature units
    amplitude_bounds: tuple[float, float] = (1e-3, 1e2)  # variance of standardised outputs
    noise_bounds: tuple[float, float] = (1e-6, 1e1)  # variance of standardised outputs
    n_restarts: int = 1  # sklearn optimiser restarts (fit only)
    beta_limit_rad: float = 0.3  # Gamma^-1 output beta is clipped to +-this
    std_floor: float = 1e-3  # minimum output std (output units) before standardising
    jitter: float = 1e-10  # diagonal added to K (sklearn's default alpha)


class GPBank:
    """C independent GPs (one per output column) sharing one training input matrix X (N, d)."""

    def __init__(self, dim_in: int, dim_out: int, cfg: ModelConfig):
        self.cfg = cfg
        self.amplitude = np.ones(dim_out)
        self.length_scales = np.ones((dim_out, dim_in))
        self.noise = np.full(dim_out, 1e-2)
        self.X = np.zeros((0, dim_in))
        self.Y = np.zeros((0, dim_out))

    # -- training -----------------------------------------------------------------------------
    def _standardise(self, Y: np.ndarray) -> None:
        self.y_mean = Y.mean(axis=0)
        self.y_std = np.maximum(Y.std(axis=0), self.cfg.std_floor)

    def optimise(self, X: np.ndarray, Y: np.ndarray, random_state: int = 0) -> None:
        """Optimise every column's hyper-parameters with scikit-learn, then ``refit``."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        self._standardise(Y)
        Yn = (Y - self.y_mean) / self.y_std
        c = self.cfg
        for j in range(Y.shape[1]):
            kernel = ConstantKernel(1.0, c.amplitude_bounds) * RBF(
                np.ones(X.shape[1]), c.length_scale_bounds
            ) + WhiteKernel(1e-2, c.noise_bounds)
            gpr = GaussianProcessRegressor(kernel, alpha=c.jitter, n_restarts_optimizer=c.n_restarts,
                                           random_state=random_state)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # convergence warnings at bounds are expected
                gpr.fit(X, Yn[:, j])
            k = gpr.kernel_
            self.amplitude[j] = k.k1.k1.constant_value
            self.length_scales[j] = np.atleast_1d(k.k1.k2.length_scale)
            self.noise[j] = k.k2.noise_level
        # An input dimension without spread in the data (the rotation of a round object) carries
        # no information and no gradient: make the GP ignore it instead of keeping the initial 1.
        flat = X.std(axis=0) < 1e-9
        self.length_scales[:, flat] = c.length_scale_bounds[1]
        self.refit(X, Y)

    def refit(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Re-solve ``K alpha = y`` per column with FIXED hyper-parameters (Cholesky)."""
        X = np.ascontiguousarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if len(X) == 0:
            raise ModelError("cannot fit a GP on an empty data set")
        self.X, self.Y = X, Y
        self._standardise(Y)
        Yn = (Y - self.y_mean) / self.y_std
        C, N = Y.shape[1], len(X)
        self.chol = np.zeros((C, N, N))
        self.alpha = np.zeros((C, N))
        for j in range(C):
            K = self._k(X, X, j) + (self.noise[j] + self.cfg.jitter) * np.eye(N)
            try:
                L = cholesky(K, lower=True)
            except np.linalg.LinAlgError as exc:
                raise ModelError(f"kernel matrix of output {j} is not positive definite") from exc
            self.chol[j] = L
            self.alpha[j] = cho_solve((L, True), Yn[:, j])
        self._precompute()

    def _k(self, A: np.ndarray, B: np.ndarray, j: int) -> np.ndarray:
        a, b = A / self.length_scales[j], B / self.length_scales[j]
        sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
        return self.amplitude[j] * np.exp(-0.5 * np.maximum(sq, 0.0))

    def _precompute(self) -> None:
        # log k_j(x, x_i) = -0.5|x/l_j|^2 + x.(x_i/l_j^2) - 0.5|x_i/l_j|^2. With augmented inputs
        # [x, x*x, 1] (one column per query point) this is ONE (C*(N+1), 2d+1) @ (2d+1, n) matmul
        # for all columns j and points; the result viewed as (C, N+1, n) is exponentiated in place
        # and contracted with the weights (C, 1, N+1) by one batched matmul -> (C, 1, n). Row N of
        # every column block is zero (exp(0) = 1) and carries the output mean as its weight.
        C, N = self.alpha.shape
        d = self.X.shape[1]
        inv_l2 = 1.0 / self.length_scales**2  # (C, d)
        WT = np.zeros((C, N + 1, 2 * d + 1))
        WT[:, :N, :d] = self.X[None] * inv_l2[:, None, :]
        WT[:, :N, d:2 * d] = -0.5 * inv_l2[:, None, :]
        WT[:, :N, 2 * d] = -0.5 * (self.X[None] ** 2 * inv_l2[:, None, :]).sum(2)
        self._WT = WT.reshape(C * (N + 1), 2 * d + 1)
        w = np.empty((C, 1, N + 1))
        w[:, 0, :N] = self.amplitude[:, None] * self.alpha * self.y_std[:, None]  # amplitude, std folded
        w[:, 0, N] = self.y_mean
        self._w = w
        self._C, self._N, self._d = C, N, d
        self._chol_inv = None  # L^-1 per column, made on the first latent_std call after a (re)fit

    def kernel_arrays(self, in_scale=None, out_scale=None) -> tuple[np.ndarray, np.ndarray]:
        """``(WT (C*(N+1), 2d+1), w (C, 1, N+1))`` of ``predict_columns`` with an input scaling
        (features = ``in_scale * inputs``) and an output scaling folded in (copies)."""
        WT, w = self._WT.copy(), self._w.copy()
        if in_scale is not None:
            s = np.asarray(in_scale, dtype=float)
            WT[:, :self._d] *= s
            WT[:, self._d:2 * self._d] *= s * s
        if out_scale is not None:
            w *= np.asarray(out_scale, dtype=float)[:, None, None]
        return WT, w

    def augment(self, X: np.ndarray) -> np.ndarray:
        """``[X, X*X, 1]`` rows for ``predict_augmented``."""
        n, d = X.shape
        Xa = np.empty((n, 2 * d + 1))
        Xa[:, :d] = X
        np.multiply(X, X, out=Xa[:, d:2 * d])
        Xa[:, 2 * d] = 1.0
        return Xa

    # -- prediction ---------------------------------------------------------------------------
    def predict(self, X: np.ndarray) -> np.ndarray:
        """Posterior means ``(n, C)`` in output units (NumPy only)."""
        return self.predict_augmented(self.augment(np.asarray(X, dtype=float)))

    def predict_augmented(self, Xa: np.ndarray) -> np.ndarray:
        """Posterior means ``(n, C)`` from augmented inputs ``[X, X*X, 1]`` rows ``(n, 2d+1)``."""
        return predict_columns(self._WT, self._w, np.ascontiguousarray(Xa.T))[:, 0].T

    def predict_std(self, X: np.ndarray) -> np.ndarray:
        """Posterior standard deviations ``(n, C)`` in output units (includes the noise level)."""
        out = np.zeros((len(X), self._C))
        for j in range(self._C):
            Ks = self._k(X, self.X, j)
            v = solve_triangular(self.chol[j], Ks.T, lower=True)
            var = self.amplitude[j] + self.noise[j] - (v * v).sum(0)
            out[:, j] = np.sqrt(np.maximum(var, 0.0)) * self.y_std[j]
        return out

    def latent_std(self, Xa: np.ndarray, columns: int | None = None) -> np.ndarray:
        """Posterior standard deviations ``(c, n)`` of the first ``columns`` latent functions (all by
        default; no noise term) in output units, from augmented inputs ``Xa (n, 2d+1)`` (``augment``),
        float64 throughout: the kernel values of ``predict_columns`` without their means' row, then
        ``v = L^-1 k`` with L^-1 cached per (re)fit (better conditioned than K^-1: its condition number
        is the square root of K's)."""
        N = self._N
        c = self._C if columns is None else int(columns)
        if self._chol_inv is None:
            eye = np.eye(N)
            self._chol_inv = np.stack([solve_triangular(self.chol[j], eye, lower=True) for j in range(self._C)])
        XaT = np.ascontiguousarray(Xa.T)
        k = np.exp(self._WT[:c * (N + 1)] @ XaT).reshape(c, N + 1, -1)[:, :N]  # kernel / amplitude
        v = np.matmul(self._chol_inv[:c], k)
        amp = self.amplitude[:c, None]
        var = amp - amp * amp * np.einsum("cnq,cnq->cq", v, v)
        return np.sqrt(np.maximum(var, 0.0)) * self.y_std[:c, None]

    def hypers_dict(self) -> list[dict]:
        return [{"amplitude": float(self.amplitude[j]), "length_scales": self.length_scales[j].tolist(),
                 "noise": float(self.noise[j])} for j in range(len(self.amplitude))]

    def set_hypers(self, hypers: list[dict]) -> None:
        self.amplitude = np.array([h["amplitude"] for h in hypers], dtype=float)
        self.length_scales = np.array([h["length_scales"] for h in hypers], dtype=float)
        self.noise = np.array([h["noise"] for h in hypers], dtype=float)


def predict_columns(WT: np.ndarray, w: np.ndarray, XaT: np.ndarray, work: np.ndarray | None = None,
                    out: np.ndarray | None = None) -> np.ndarray:
    """Batched posterior means of C GP columns at n points (the MPC hot path).

    ``WT (C*(N+1), 2d+1)`` and ``w (C, 1, N+1)`` from ``GPBank.kernel_arrays``; ``XaT (2d+1, n)``
    augmented inputs ``[x; x*x; 1]`` as contiguous rows; optional buffers ``work (C*(N+1), n)``
    and ``out (C, 1, n)``. Returns ``out``: one matmul for the exponents of all columns, one
    in-place exp, one batched matmul with the weights (means included).
    """
    k = np.matmul(WT, XaT, out=work)
    np.exp(k, out=k)
    return np.matmul(w, k.reshape(w.shape[0], w.shape[2], k.shape[1]), out=out)


def _deviation(k64, k32, XaT: np.ndarray, tolerance: np.ndarray) -> float:
    """max over output columns of max |float32 - float64 prediction| / tolerance of the column."""
    y64 = predict_columns(*k64, XaT)[:, 0]
    y32 = predict_columns(*k32, XaT.astype(np.float32))[:, 0].astype(np.float64)
    return float((np.abs(y32 - y64).max(axis=1) / tolerance).max())


@dataclass(frozen=True)
class RolloutKernels:
    """``predict_columns`` arrays of both models with the feature and unit scales folded in.

    forward: augmented rows ``[cos a, sin a, beta, (.)^2, 1]`` -> ``g`` (m, m, rad);
    inverse: augmented rows ``[g, g^2, 1]`` with ``g`` in (m, m, rad) -> ``(cos a, sin a, beta)``
    (alpha = atan2, beta clipped to +-beta_limit). Rebuilt on every (re)fit.
    error_ratio: for float32 arrays, the largest deviation from the float64 arrays on the probe
    points as a fraction of ``FLOAT32_TOLERANCE`` (0 for float64; see ``PushModels.rollout_kernels``).
    """

    forward: tuple[np.ndarray, np.ndarray]
    inverse: tuple[np.ndarray, np.ndarray]
    beta_limit: float
    error_ratio: float = 0.0

    @property
    def dtype(self) -> np.dtype:
        return self.forward[0].dtype

    def astype(self, dtype) -> RolloutKernels:
        f, i = self.forward, self.inverse
        return RolloutKernels((f[0].astype(dtype), f[1].astype(dtype)), (i[0].astype(dtype), i[1].astype(dtype)),
                              self.beta_limit)


# A float32 copy of the rollout kernels is used only if no output deviates from float64 by more
# than these on the probe points. Gamma: (m, m, rad) per push; Gamma^-1: (cos a, sin a, beta), i.e.
# about rad of alpha and beta. Both are >= 100x below what the loop can resolve (perception ~0.2 mm
# / 2e-3 rad; MPC candidates 1 mm / 0.02 rad apart).
FLOAT32_TOLERANCE = {"forward": np.array([1e-5, 1e-5, 1e-4]), "inverse": np.array([5e-4, 5e-4, 5e-4])}


class PushModels:
    """Gamma and Gamma^-1 learned from one ``PushDataset`` (domain and codomain swapped).

    Satisfies ``unopush.core.rollout_model.RolloutModel``: ``forward(U (n,2)) -> G (n,3)`` and
    ``inverse(G (n,3)) -> U (n,2)``, both batched; units rad / (m, m, rad); and
    ``KernelRolloutModel``: ``rollout_kernels(precision)``, the planner's faster path.
    """

    def __init__(self, config: ModelConfig | None = None, metadata: dict | None = None):
        self.config = config or ModelConfig()
        self.metadata: dict = dict(metadata or {})
        self._fwd = GPBank(3, 3, self.config)
        self._inv = GPBank(3, 3, self.config)
        self._dataset = PushDataset()
        self._fitted = False
        c = self.config
        self._in_scale = np.array([c.translation_scale, c.translation_scale, c.rotation_scale])
        self._out_scale = 1.0 / self._in_scale

    # -- features -----------------------------------------------------------------------------
    def control_features(self, U) -> np.ndarray:
        U = np.asarray(U, dtype=float)
        return np.stack([np.cos(U[:, 0]), np.sin(U[:, 0]), self.config.beta_feature_scale * U[:, 1]], 1)

    def motion_features(self, G) -> np.ndarray:
        c = self.config
        return np.asarray(G, dtype=float) * np.array([c.translation_scale, c.translation_scale,
                                                       c.rotation_scale])

    # -- training -----------------------------------------------------------------------------
    @property
    def dataset(self) -> PushDataset:
        """The data set the models were last (re)fitted on (a copy is stored)."""
        return self._dataset

    def _xy(self, dataset: PushDataset) -> tuple[np.ndarray, np.ndarray]:
        if len(dataset) == 0:
            raise ModelError("cannot fit push models on an empty data set")
        U, G = dataset.controls, dataset.motions
        Uc = np.stack([np.cos(U[:, 0]), np.sin(U[:, 0]), U[:, 1]], 1)
        return U, G, Uc

    def fit(self, dataset: PushDataset, optimise: bool = True, rng: np.random.Generator | None = None):
        """Fit both models; ``optimise`` runs scikit-learn's hyper-parameter search (slow, rare)."""
        U, G, Uc = self._xy(dataset)
        self._dataset = dataset.copy()
        if optimise:
            seed = int(rng.integers(2**31 - 1)) if rng is not None else 0
            self._fwd.optimise(self.control_features(U), self.motion_features(G), seed)
            self._inv.optimise(self.motion_features(G), Uc, seed)
            self._cache_step()
            self._cache_kernels()
        else:
            self._refit(U, G, Uc)
        self._fitted = True
        return self

    def refit(self, dataset: PushDataset):
        """Refit on ``dataset`` with the current (fixed) hyper-parameters: Cholesky only."""
        U, G, Uc = self._xy(dataset)
        self._dataset = dataset.copy()
        self._refit(U, G, Uc)
        self._fitted = True
        return self

    @property
    def typical_step_m(self) -> float:
        """Median translation of the data set's motions (m): the scale Gamma^-1 knows about."""
        return self._typical_step

    def _cache_step(self) -> None:
        self._typical_step = float(np.median(np.hypot(self._dataset.motions[:, 0], self._dataset.motions[:, 1])))

    def _refit(self, U, G, Uc) -> None:
        self._cache_step()
        self._fwd.refit(self.control_features(U), self.motion_features(G))
        self._inv.refit(self.motion_features(G), Uc)
        self._cache_kernels()

    def _cache_kernels(self) -> None:
        # Feature and unit scales folded into the kernel arrays: Gamma takes [cos a, sin a, beta]
        # and returns (m, m, rad); Gamma^-1 takes g in (m, m, rad) and returns (cos a, sin a, beta).
        fwd_in = np.array([1.0, 1.0, self.config.beta_feature_scale])
        self._kernels = RolloutKernels(self._fwd.kernel_arrays(fwd_in, self._out_scale),
                                       self._inv.kernel_arrays(self._in_scale), self.config.beta_limit_rad)
        self._kernels32 = None  # built and checked on first use (rollout_kernels("float32"))

    def rollout_kernels(self, precision: str = "float64") -> RolloutKernels:
        """The precomputed arrays of the batched hot path (see ``RolloutKernels``).

        ``precision="float32"`` returns float32 arrays (about 1.5x faster rollouts) if they pass a
        check against float64 made once per (re)fit, else the float64 arrays: on probe points (the
        training inputs plus 64 seeded random controls and their predicted motions) no output may
        deviate by more than ``FLOAT32_TOLERANCE``. float32 loses precision in the GP mean's sum of
        large alternating weights (K is ill-conditioned at low noise), so a check, not a fixed rule,
        decides.
        """
        self._check()
        if precision == "float64":
            return self._kernels
        if precision != "float32":
            raise ModelError(f"unknown rollout precision {precision!r}")
        if self._kernels32 is None:
            self._kernels32 = self._validated_float32()
        return self._kernels32

    def _validated_float32(self) -> RolloutKernels:
        k64 = self._kernels
        rng = np.random.default_rng(0)
        lim = self.config.beta_limit_rad
        U = np.concatenate([self._dataset.controls,
                            np.stack([rng.uniform(-np.pi, np.pi, 64), rng.uniform(-lim, lim, 64)], 1)])
        G = np.concatenate([self._dataset.motions, self.forward(U), np.zeros((1, 3))])
        k32 = k64.astype(np.float32)
        ratio = max(_deviation(k64.forward, k32.forward, self._control_rows(U), FLOAT32_TOLERANCE["forward"]),
                    _deviation(k64.inverse, k32.inverse, self._motion_rows(G), FLOAT32_TOLERANCE["inverse"]))
        return replace(k32, error_ratio=ratio) if ratio <= 1.0 else k64

    @staticmethod
    def _control_rows(U: np.ndarray) -> np.ndarray:
        """Augmented Gamma input rows ``[cos a, sin a, beta, (.)^2, 1]`` (beta scale is folded in)."""
        XaT = np.empty((7, U.shape[0]))
        np.cos(U[:, 0], out=XaT[0])
        np.sin(U[:, 0], out=XaT[1])
        XaT[2] = U[:, 1]
        np.multiply(XaT[:3], XaT[:3], out=XaT[3:6])
        XaT[6] = 1.0
        return XaT

    @staticmethod
    def _motion_rows(G: np.ndarray) -> np.ndarray:
        """Augmented Gamma^-1 input rows ``[g, g^2, 1]`` with g in (m, m, rad)."""
        XaT = np.empty((7, G.shape[0]))
        XaT[:3] = G.T
        np.multiply(XaT[:3], XaT[:3], out=XaT[3:6])
        XaT[6] = 1.0
        return XaT

    # -- prediction ---------------------------------------------------------------------------
    def _check(self) -> None:
        if not self._fitted:
            raise ModelError("push models are not fitted")

    def forward(self, U) -> np.ndarray:
        """Gamma: controls ``(n, 2)`` (rad) -> mean body-frame motions ``(n, 3)`` (m, m, rad)."""
        self._check()
        XaT = self._control_rows(np.asarray(U, dtype=float))
        return predict_columns(*self._kernels.forward, XaT)[:, 0].T.copy()

    def forward_translation_std(self, U) -> np.ndarray:
        """Gamma's epistemic uncertainty at controls ``U (n, 2)`` (rad): ``sqrt(std_x^2 + std_y^2)`` (m)
        of the latent translation columns (no noise term; float64). Small near the data, up to the
        prior's (the data's spread) far from it; the MPC's ``risk_weight`` uses it."""
        self._check()
        U = np.asarray(U, dtype=float)
        features = self._fwd.augment(self.control_features(U))
        std = self._fwd.latent_std(features, columns=2) / self.config.translation_scale
        return np.hypot(std[0], std[1])

    def inverse(self, G) -> np.ndarray:
        """Gamma^-1: body-frame motions ``(n, 3)`` -> controls ``(n, 2)``; alpha via atan2, beta clipped."""
        self._check()
        G = np.asarray(G, dtype=float)
        Y = predict_columns(*self._kernels.inverse, self._motion_rows(G))[:, 0]
        lim = self.config.beta_limit_rad
        out = np.empty((G.shape[0], 2))
        np.arctan2(Y[1], Y[0], out=out[:, 0])
        np.clip(Y[2], -lim, lim, out=out[:, 1])
        return out

    # -- serialisation ------------------------------------------------------------------------
    def hyperparameters(self) -> dict:
        return {"forward": self._fwd.hypers_dict(), "inverse": self._inv.hypers_dict()}

    def to_dict(self, metadata: dict | None = None) -> dict:
        """Plain JSON-able dict; ``from_dict`` of it predicts identically."""
        self._check()
        meta = {**self.metadata, **(metadata or {}), "N": len(self._dataset)}
        cfg = asdict(self.config)
        cfg = {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()}
        return {"format": FORMAT, "config": cfg, "metadata": meta, "dataset": self._dataset.to_dict(),
                "hyperparameters": self.hyperparameters()}

    @classmethod
    def from_dict(cls, d: dict) -> PushModels:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ModelError(f"not a {FORMAT} document (format={d.get('format') if isinstance(d, dict) else None})")
        try:
            cfg = {k: tuple(v) if isinstance(v, list) else v for k, v in d.get("config", {}).items()}
            out = cls(ModelConfig(**cfg), d.get("metadata", {}))
            out._fwd.set_hypers(d["hyperparameters"]["forward"])
            out._inv.set_hypers(d["hyperparameters"]["inverse"])
            dataset = PushDataset.from_dict(d["dataset"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"bad model document: {exc}") from exc
        return out.refit(dataset)

    def copy(self) -> PushModels:
        """Deep copy (for transfer to another object)."""
        return _copy.deepcopy(self)

    def sklearn_regressors(self) -> tuple[list, list]:
        """Fixed-kernel scikit-learn regressors equal to the columns (naive baseline, bench only)."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        self._check()
        out = []
        for bank in (self._fwd, self._inv):
            regs = []
            Yn = (bank.Y - bank.y_mean) / bank.y_std
            for j in range(len(bank.amplitude)):
                k = ConstantKernel(bank.amplitude[j], "fixed") * RBF(bank.length_scales[j], "fixed") \
                    + WhiteKernel(bank.noise[j], "fixed")
                regs.append(GaussianProcessRegressor(k, alpha=self.config.jitter, optimizer=None)
                            .fit(bank.X, Yn[:, j]))
            out.append(regs)
        return out[0], out[1]

    def bank(self, which: str) -> GPBank:
        """The ``"forward"`` or ``"inverse"`` GP bank (for the naive baseline and tests)."""
        return self._fwd if which == "forward" else self._inv
