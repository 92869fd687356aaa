"""Checkpoints are data: saving and loading Stable-Baselines3 models without running code.

An SB3 ``.zip`` holds the network weights (``*.pth``, read by ``torch.load(weights_only=True)``,
which accepts tensors and plain containers only) and a JSON ``data`` member in which SB3
*pickles* (cloudpickle, base64) every field JSON cannot hold: the policy class, the spaces, the
learning-rate and clip-range schedules, buffers, ``policy_kwargs`` with an activation class.
Unpickling runs whatever code the file names, so :func:`load_model` never lets SB3 unpickle:
it reads ``data`` as JSON first (bounded, strict), and rebuilds every pickled field it knows
from the field's readable summary that SB3 writes beside it or from the training settings
(:data:`REBUILT`), passing them to ``load`` as ``custom_objects``. A pickled field it does not
know is refused with :class:`CheckpointError` naming it, unless the caller trusts the file
(``trust=True``, ``washout-gym evaluate --trust-checkpoint``), in which case SB3 loads it as it
would by itself.

washout-gym's own checkpoint is one zip, written atomically (:mod:`washout_gym.envs.util.io`): SB3's
members plus ``washout_gym/checkpoint.json`` and arrays under ``washout_gym/``: the reward /
observation normalisation statistics (:class:`NormalizationStats`, VecNormalize's running
means, variances and counts) and, for an off-policy ``last`` checkpoint, the replay buffer. So
model, statistics and buffer are always of the same step, and nothing in them is pickled. Plain
``PPO.load`` still reads it (it ignores the extra members). A ``<stem>_vecnormalize.pkl`` from
an older run is a pickle: refused unless trusted.
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.io import atomic_path
from washout_gym.envs.util.reading import (
    current_limits,
    open_archive,
    parse_json,
    read_member,
    read_npy,
)
from washout_gym.envs.util.text import quote, show

FORMAT = "washout-gym/checkpoint/1"
"""The ``format`` of ``washout_gym/checkpoint.json`` inside a checkpoint."""

PREFIX = "washout_gym/"
SB3_MEMBERS = ("data", "_stable_baselines3_version", "system_info.txt")
STATS_FIELDS = ("obs_mean", "obs_var", "ret_mean", "ret_var", "returns")
REPLAY_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones",
                 "timeouts")

REBUILT: dict[str, str] = {
    "policy_class": "the algorithm's MlpPolicy (the summary's module must match)",
    "observation_space": "a Box from the summary's shape, dtype, low and high",
    "action_space": "a Box from the summary's shape, dtype, low and high",
    "policy_kwargs": "the summary's values, activation classes from a fixed table",
    "lr_schedule": "rebuilt by SB3 from learning_rate",
    "clip_range": "the summary's ConstantSchedule value, or the training setting",
    "clip_range_vf": "the summary's ConstantSchedule value, or the training setting",
    "train_freq": "the training setting (default 1 step)",
    "action_noise": "the summary's NormalActionNoise mean and sigma, or the training setting",
    "rollout_buffer_class": "SB3's default",
    "replay_buffer_class": "SB3's default",
    "_last_obs": "none (reset before training)",
    "_last_original_obs": "none",
    "_last_episode_starts": "none",
    "ep_info_buffer": "empty",
    "ep_success_buffer": "empty",
}
"""Pickled SB3 fields :func:`load_model` rebuilds without unpickling, and from what."""

_POLICY_MODULES = {"ppo": "stable_baselines3.common.policies",
                   "sac": "stable_baselines3.sac.policies",
                   "td3": "stable_baselines3.td3.policies"}

_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu", "ELU": "elu", "LeakyReLU": "leaky_relu",
                "SiLU": "silu"}


def activation_class(name: str) -> Any:
    """The torch activation class of a config name (``tanh``, ``relu``, ...)."""
    import torch.nn as nn

    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU,
            "silu": nn.SiLU}[name]


# ---------------------------------------------------------------------------------------------
# Normalisation statistics as arrays
# ---------------------------------------------------------------------------------------------

@dataclass
class NormalizationStats:
    """VecNormalize's state, as numbers: whether observations / rewards are normalised, the
    clip bounds, gamma, epsilon, the running mean / variance / count of observations (None
    when they are not normalised) and of discounted returns, and the per-member returns."""

    norm_obs: bool
    norm_reward: bool
    clip_obs: float
    clip_reward: float
    gamma: float
    epsilon: float
    obs_mean: np.ndarray | None
    obs_var: np.ndarray | None
    obs_count: float
    ret_mean: np.ndarray
    ret_var: np.ndarray
    ret_count: float
    returns: np.ndarray

    @classmethod
    def of(cls, vn: Any) -> NormalizationStats:
        """The statistics of a ``VecNormalize``."""
        obs: Any = getattr(vn, "obs_rms", None)
        if obs is not None and not hasattr(obs, "mean"):
            obs = None  # a dict of statistics (Dict observation spaces): not used here
        return cls(bool(vn.norm_obs), bool(vn.norm_reward), float(vn.clip_obs),
                   float(vn.clip_reward), float(vn.gamma), float(vn.epsilon),
                   None if obs is None else np.array(obs.mean, dtype=np.float64),
                   None if obs is None else np.array(obs.var, dtype=np.float64),
                   0.0 if obs is None else float(obs.count),
                   np.array(vn.ret_rms.mean, dtype=np.float64),
                   np.array(vn.ret_rms.var, dtype=np.float64), float(vn.ret_rms.count),
                   np.array(vn.returns, dtype=np.float64))

    def wrap(self, venv: Any, training: bool) -> Any:
        """A ``VecNormalize`` around ``venv`` with these statistics."""
        from stable_baselines3.common.vec_env import VecNormalize

        vn: Any = VecNormalize(venv, training=training, norm_obs=self.norm_obs,
                               norm_reward=self.norm_reward, clip_obs=self.clip_obs,
                               clip_reward=self.clip_reward, gamma=self.gamma,
                               epsilon=self.epsilon)
        if self.norm_obs and self.obs_mean is not None and self.obs_var is not None:
            if vn.obs_rms.mean.shape != self.obs_mean.shape:
                raise CheckpointError(f"normalisation statistics are for observations of "
                                      f"shape {self.obs_mean.shape}, the env has "
                                      f"{vn.obs_rms.mean.shape}")
            vn.obs_rms.mean, vn.obs_rms.var = self.obs_mean.copy(), self.obs_var.copy()
            vn.obs_rms.count = self.obs_count
        vn.ret_rms.mean, vn.ret_rms.var = self.ret_mean.copy(), self.ret_var.copy()
        vn.ret_rms.count = self.ret_count
        if self.returns.shape == vn.returns.shape:
            vn.returns = self.returns.copy()
        return vn

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """Observations normalised as VecNormalize does at predict time."""
        if not self.norm_obs or self.obs_mean is None or self.obs_var is None:
            return obs
        out = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(out, -self.clip_obs, self.clip_obs).astype(np.float32)

    def meta(self) -> dict[str, Any]:
        """The JSON-able scalars (flags, clip bounds, gamma, epsilon, counts); the arrays are in
        :meth:`arrays`."""
        return {"norm_obs": self.norm_obs, "norm_reward": self.norm_reward,
                "clip_obs": self.clip_obs, "clip_reward": self.clip_reward,
                "gamma": self.gamma, "epsilon": self.epsilon, "obs_count": self.obs_count,
                "ret_count": self.ret_count}

    def arrays(self) -> dict[str, np.ndarray]:
        """The statistics' arrays by name: the return statistics and per-member returns, and the
        observation mean / variance when they are kept."""
        out = {"ret_mean": self.ret_mean, "ret_var": self.ret_var, "returns": self.returns}
        if self.obs_mean is not None and self.obs_var is not None:
            out.update(obs_mean=self.obs_mean, obs_var=self.obs_var)
        return out

    @classmethod
    def from_parts(cls, meta: Any, arrays: Mapping[str, np.ndarray], where: str
                   ) -> NormalizationStats:
        """Rebuild from :meth:`meta` and :meth:`arrays` as read back (checked)."""
        if not isinstance(meta, dict):
            raise CheckpointError(f"{where}: 'vecnormalize' must be a mapping")
        try:
            flags = {k: meta[k] for k in ("norm_obs", "norm_reward")}
            nums = {k: meta[k] for k in ("clip_obs", "clip_reward", "gamma", "epsilon",
                                         "obs_count", "ret_count")}
            ret_mean, ret_var, returns = (arrays[k] for k in ("ret_mean", "ret_var",
                                                               "returns"))
        except KeyError as exc:
            raise CheckpointError(f"{where}: normalisation statistics lack {exc}") from None
        if not all(isinstance(v, bool) for v in flags.values()) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in nums.values()):
            raise CheckpointError(f"{where}: malformed normalisation settings "
                                  f"{quote(meta)}")
        obs_mean, obs_var = arrays.get("obs_mean"), arrays.get("obs_var")
        for name, a in arrays.items():
            if not np.all(np.isfinite(a)):
                raise CheckpointError(f"{where}: normalisation array {name!r} is not finite")
        return cls(flags["norm_obs"], flags["norm_reward"], float(nums["clip_obs"]),
                   float(nums["clip_reward"]), float(nums["gamma"]), float(nums["epsilon"]),
                   obs_mean, obs_var, float(nums["obs_count"]), ret_mean, ret_var,
                   float(nums["ret_count"]), returns)


# ---------------------------------------------------------------------------------------------
# Saving
# ---------------------------------------------------------------------------------------------

def save_checkpoint(model: Any, path: str | Path, stats: NormalizationStats | None = None,
                    replay_buffer: bool = False) -> Path:
    """Write ``model`` (+ ``stats``, + its replay buffer with ``replay_buffer``) as one zip,
    atomically: a reader or a crash sees the old checkpoint or the whole new one."""
    target = Path(path)
    with atomic_path(target, suffix=".zip") as tmp:
        model.save(tmp)
        meta: dict[str, Any] = {"format": FORMAT}
        with zipfile.ZipFile(tmp, "a", compression=zipfile.ZIP_DEFLATED) as zf:
            if stats is not None:
                meta["vecnormalize"] = stats.meta()
                for name, a in stats.arrays().items():
                    _write_npy(zf, f"{PREFIX}vecnormalize/{name}.npy", a)
            if replay_buffer:
                rb = model.replay_buffer
                meta["replay_buffer"] = {"pos": int(rb.pos), "full": bool(rb.full)}
                for name in REPLAY_FIELDS:
                    buf = getattr(rb, name, None)
                    if buf is not None:
                        _write_npy(zf, f"{PREFIX}replay_buffer/{name}.npy", buf, stored=True)
            zf.writestr(f"{PREFIX}checkpoint.json", json.dumps(meta, indent=1))
    return target


def _write_npy(zf: zipfile.ZipFile, name: str, a: np.ndarray, stored: bool = False) -> None:
    arr = np.ascontiguousarray(a)
    kw: dict[str, Any] = {"force_zip64": arr.nbytes > 2**30}
    info = zipfile.ZipInfo(name)
    info.compress_type = zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED
    with zf.open(info, "w", **kw) as fh:
        np.lib.format.write_array(fh, arr, allow_pickle=False)


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------

def _member_allowed(name: str) -> str | None:
    if name in SB3_MEMBERS or (name.endswith(".pth") and "/" not in name):
        return None
    if name == f"{PREFIX}checkpoint.json":
        return None
    for group, fields in (("vecnormalize", STATS_FIELDS), ("replay_buffer", REPLAY_FIELDS)):
        if name in {f"{PREFIX}{group}/{f}.npy" for f in fields}:
            return None
    return "an SB3 / washout-gym checkpoint holds only SB3's members ('data', '*.pth', ...) " \
           "and washout-gym's under 'washout_gym/'"


@dataclass
class CheckpointContents:
    """What :func:`read_checkpoint` found: SB3's ``data`` (JSON, pickled fields still
    encoded), washout-gym's metadata, the normalisation statistics (or None), whether a replay
    buffer is inside."""

    path: Path
    data: dict[str, Any]
    meta: dict[str, Any]
    stats: NormalizationStats | None
    has_replay_buffer: bool

    def pickled_fields(self) -> list[str]:
        """Fields of ``data`` SB3 would unpickle."""
        return [k for k, v in self.data.items() if isinstance(v, dict) and ":serialized:" in v]


def read_checkpoint(path: str | Path) -> CheckpointContents:
    """Read a checkpoint's metadata and statistics without unpickling anything; members are
    checked by name and declared size first. :class:`CheckpointError` on anything else."""
    p = Path(path)
    with open_archive(p, "checkpoint", CheckpointError, _member_allowed) as zf:
        names = set(zf.namelist())
        if "data" not in names:
            raise CheckpointError(f"{p}: not a Stable-Baselines3 checkpoint (no 'data' member)")
        cap = current_limits().config_bytes
        for name in ("data", f"{PREFIX}checkpoint.json"):
            if name in names and zf.getinfo(name).file_size > cap:
                raise CheckpointError(f"{p}: member {name!r} is larger than the {cap} bytes "
                                      f"allowed (limit 'config_bytes')")
        data = parse_json(_utf8(read_member(zf, "data", str(p), CheckpointError), p),
                          f"{p}: member 'data'", CheckpointError)
        meta: dict[str, Any] = {}
        if f"{PREFIX}checkpoint.json" in names:
            meta = parse_json(_utf8(read_member(zf, f"{PREFIX}checkpoint.json", str(p),
                                                CheckpointError), p),
                              f"{p}: member '{PREFIX}checkpoint.json'", CheckpointError)
            if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                fmt = meta.get("format") if isinstance(meta, dict) else meta
                raise CheckpointError(f"{p}: unknown washout-gym checkpoint format "
                                      f"{quote(fmt)}; expected {FORMAT!r}")
        stats = None
        if "vecnormalize" in meta:
            arrays = {f: read_npy(zf, f"{PREFIX}vecnormalize/{f}.npy", str(p), CheckpointError,
                                  kinds="f")
                      for f in STATS_FIELDS if f"{PREFIX}vecnormalize/{f}.npy" in names}
            stats = NormalizationStats.from_parts(meta["vecnormalize"], arrays, str(p))
    if not isinstance(data, dict):
        raise CheckpointError(f"{p}: member 'data' is not a JSON object")
    return CheckpointContents(p, data, meta, stats, "replay_buffer" in meta)


def _utf8(raw: bytes, p: Path) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise CheckpointError(f"{p}: checkpoint metadata is not UTF-8 text") from None


_CONSTANT = re.compile(r"^ConstantSchedule\(val=([-+0-9.eE]+|inf|nan)\)$")


def _summary(data: dict[str, Any], key: str) -> dict[str, Any]:
    return {k: v for k, v in data[key].items() if k not in (":serialized:", ":type:")}


def _constant_schedule(summary: dict[str, Any]) -> float | None:
    m = _CONSTANT.match(str(summary.get("value_schedule", "")))
    if m is None:
        return None
    v = float(m.group(1))
    return v if math.isfinite(v) else None


def _array_text(text: Any, n: int) -> np.ndarray | None:
    """Numbers of an ndarray's printed form (``'[-10. -10. ...]'``), or None if it is not
    exactly ``n`` finite numbers."""
    if not isinstance(text, str) or "..." in text:
        return None
    body = text.strip().removeprefix("[").removesuffix("]").replace("[", " ").replace("]", " ")
    try:
        vals = np.array([float(x) for x in body.split()], dtype=np.float64)
    except ValueError:
        return None
    return vals if vals.size == n else None


def _box(summary: dict[str, Any]) -> Any | None:
    from gymnasium import spaces

    shape = summary.get("_shape")
    dtype = summary.get("dtype")
    if not isinstance(shape, list) or not all(isinstance(s, int) and 0 < s < 10**6
                                              for s in shape):
        return None
    if dtype not in ("float32", "float64"):
        return None
    n = int(np.prod(shape))
    low = _array_text(summary.get("low"), n)
    high = _array_text(summary.get("high"), n)
    if low is None or high is None:
        return None
    dt = np.dtype(dtype)
    return spaces.Box(low=low.reshape(shape).astype(dt), high=high.reshape(shape).astype(dt),
                      dtype=dt)


def _policy_kwargs(summary: dict[str, Any]) -> dict[str, Any] | None:
    out: dict[str, Any] = {}
    for k, v in summary.items():
        if k == "activation_fn":
            m = re.fullmatch(r"<class 'torch\.nn\.modules\.activation\.(\w+)'>", str(v))
            if m is None or m.group(1) not in _ACTIVATIONS:
                return None
            out[k] = activation_class(_ACTIVATIONS[m.group(1)])
        elif isinstance(v, str) and v.startswith("<"):
            return None  # another class or function: not rebuilt
        else:
            out[k] = v
    return out


def _rebuild(contents: CheckpointContents, algo: str, settings: Mapping[str, Any]
             ) -> tuple[dict[str, Any], list[str]]:
    """``custom_objects`` for every pickled field that can be rebuilt; the others' names."""
    from stable_baselines3.common.noise import NormalActionNoise

    from washout_gym.agents.algorithms import algorithm_class

    data = contents.data
    objects: dict[str, Any] = {}
    refused: list[str] = []
    for key in contents.pickled_fields():
        summary = _summary(data, key)
        value: Any = None
        ok = True
        if key in settings:
            value = settings[key]
        elif key == "policy_class":
            ok = summary.get("__module__") == _POLICY_MODULES.get(algo)
            value = algorithm_class(algo).policy_aliases["MlpPolicy"]
        elif key in ("observation_space", "action_space"):
            value = _box(summary)
            ok = value is not None
        elif key == "policy_kwargs":
            value = _policy_kwargs(summary)
            ok = value is not None
        elif key in ("clip_range", "clip_range_vf"):
            value = _constant_schedule(summary)
            ok = value is not None
        elif key == "train_freq":
            value = 1
        elif key == "action_noise":
            mu = _array_text(summary.get("_mu"), _action_dim(data))
            sigma = _array_text(summary.get("_sigma"), _action_dim(data))
            ok = mu is not None and sigma is not None and \
                data[key].get(":type:", "").endswith(".NormalActionNoise'>")
            value = NormalActionNoise(mu, sigma) if ok and mu is not None and \
                sigma is not None else None
        elif key in ("ep_info_buffer", "ep_success_buffer", "_last_obs", "_last_original_obs",
                     "_last_episode_starts", "lr_schedule", "rollout_buffer_class",
                     "replay_buffer_class"):
            value = None
        else:
            ok = False
        if ok:
            objects[key] = value
        else:
            refused.append(key)
    return objects, refused


def _action_dim(data: dict[str, Any]) -> int:
    space = data.get("action_space")
    shape = space.get("_shape") if isinstance(space, dict) else None
    return int(np.prod(shape)) if isinstance(shape, list) and shape else 0


MAX_LAYER_WIDTH = 4096
"""Widest hidden layer a checkpoint's ``policy_kwargs.net_arch`` may declare."""

MAX_LAYERS = 16
"""Most hidden layers a checkpoint's ``net_arch`` may declare (per network)."""

MAX_CRITICS = 10
"""Most critics (``n_critics``, SAC / TD3) a checkpoint may declare."""


def _declared_widths(net_arch: Any, where: str) -> list[int]:
    """Every hidden-layer width of an SB3 ``net_arch`` (a list of widths, or a mapping of
    network name (``pi``, ``vf``, ``qf``) to one), checked against the bounds."""
    if net_arch is None:
        return []
    nets = list(net_arch.items()) if isinstance(net_arch, dict) else [("net_arch", net_arch)]
    widths: list[int] = []
    for name, arch in nets:
        if not isinstance(arch, list) or len(arch) > MAX_LAYERS or not all(
                isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_LAYER_WIDTH
                for w in arch):
            raise CheckpointError(
                f"{where}: policy_kwargs.net_arch {quote(net_arch)} is not allowed: network "
                f"{quote(name)} must be a list of at most {MAX_LAYERS} layer widths, each an "
                f"integer in [1, {MAX_LAYER_WIDTH}]")
        widths += arch
    return widths


def check_architecture(path: Path, policy_kwargs: Any) -> None:
    """Before SB3 builds anything: the network a checkpoint declares (``policy_kwargs``'s
    ``net_arch``, ``n_critics``) must be within :data:`MAX_LAYER_WIDTH`, :data:`MAX_LAYERS`
    and :data:`MAX_CRITICS`, and every declared width must be the output size of a weight
    matrix stored in the file's ``policy.pth`` (read as tensors only). A small file declaring
    8192-wide layers would otherwise make SB3 allocate gigabytes before its size mismatch."""
    if not isinstance(policy_kwargs, dict):
        return
    where = show(path)
    widths = _declared_widths(policy_kwargs.get("net_arch"), where)
    critics = policy_kwargs.get("n_critics", 1)
    if isinstance(critics, bool) or not isinstance(critics, int) or \
            not 1 <= critics <= MAX_CRITICS:
        raise CheckpointError(f"{where}: policy_kwargs.n_critics {quote(critics)} is not "
                              f"allowed; expected an integer in [1, {MAX_CRITICS}]")
    if not widths:
        return
    import io

    import torch

    with open_archive(path, "checkpoint", CheckpointError, _member_allowed) as zf:
        if "policy.pth" not in zf.namelist():
            raise CheckpointError(f"{where}: no 'policy.pth' member (the network's weights)")
        raw = read_member(zf, "policy.pth", where, CheckpointError)
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many types on a damaged file
        raise CheckpointError(f"checkpoint {where} could not be loaded: member 'policy.pth' is "
                              f"not readable as tensors: "
                              f"{type(exc).__name__}: {quote(str(exc), 300)}") from None
    rows = {int(t.shape[0]) for t in (state.values() if isinstance(state, dict) else ())
            if isinstance(t, torch.Tensor) and t.ndim == 2}
    absent = sorted({w for w in widths if w not in rows})
    if absent:
        raise CheckpointError(
            f"{where}: policy_kwargs.net_arch declares layer width(s) {absent} that no weight "
            f"matrix in 'policy.pth' has (its matrices have {sorted(rows)} rows): the "
            f"architecture does not match the stored weights; refused before building it")


def load_model(path: str | Path, algo: str, env: Any = None, *, trust: bool = False,
               settings: Mapping[str, Any] | None = None, **kwargs: Any
               ) -> tuple[Any, CheckpointContents]:
    """Load an SB3 model without unpickling anything from the file (see the module
    docstring); returns the model and what :func:`read_checkpoint` found.

    ``settings``: values for pickled fields that the training config knows better than the
    file's summary (``train_freq``, ``action_noise``, ``clip_range``), used on ``--resume``.
    ``trust``: let SB3 unpickle the fields that cannot be rebuilt (only for files you made or
    trust as you would trust code). ``kwargs`` go to SB3's ``load`` (``device``, ...)."""
    from washout_gym.agents.algorithms import algorithm_class

    contents = read_checkpoint(path)
    objects, refused = _rebuild(contents, algo, dict(settings or {}))
    if refused and not trust:
        raise CheckpointError(
            f"{contents.path}: the checkpoint holds pickled field(s) {refused} that would run "
            f"code from the file when loaded (a Python pickle can do anything) and that "
            f"washout-gym cannot rebuild from data; refused. Load it only if you trust the "
            f"file as you would trust a program: `washout-gym evaluate --trust-checkpoint` "
            f"or trust=True. Fields washout-gym rebuilds safely: {sorted(REBUILT)}")
    declared = objects.get("policy_kwargs") if "policy_kwargs" in objects else \
        _summary(contents.data, "policy_kwargs") if isinstance(
            contents.data.get("policy_kwargs"), dict) else None
    check_architecture(contents.path, declared)
    kwargs.setdefault("device", "cpu")
    try:
        model = algorithm_class(algo).load(contents.path, env=env, custom_objects=objects,
                                           **kwargs)
    except CheckpointError:
        raise
    except Exception as exc:  # SB3 raises KeyError/ValueError/RuntimeError/... on a bad file
        raise CheckpointError(f"checkpoint {str(contents.path)!r} could not be loaded as "
                              f"{algo.upper()}: {type(exc).__name__}: "
                              f"{quote(str(exc), 400)}") from None
    return model, contents


def load_replay_buffer(model: Any, contents: CheckpointContents) -> None:
    """Put the replay buffer stored in the checkpoint into ``model.replay_buffer`` (shapes
    and dtypes checked against the buffer the model allocated)."""
    p = contents.path
    rb = model.replay_buffer
    info = contents.meta.get("replay_buffer")
    if not isinstance(info, dict) or not isinstance(info.get("pos"), int) or \
            not isinstance(info.get("full"), bool):
        raise CheckpointError(f"{p}: malformed replay-buffer metadata {quote(info)}")
    allowed = {f"{PREFIX}replay_buffer/{f}.npy" for f in REPLAY_FIELDS}
    with open_archive(p, "checkpoint", CheckpointError, _member_allowed) as zf:
        for name in sorted(allowed & set(zf.namelist())):
            field = name.rsplit("/", 1)[1][:-4]
            target = getattr(rb, field, None)
            arr = read_npy(zf, name, str(p), CheckpointError, kinds="biuf")
            if target is None or target.shape != arr.shape:
                raise CheckpointError(f"{p}: replay buffer {field!r} has shape {arr.shape}, "
                                      f"the model's buffer "
                                      f"{None if target is None else target.shape} (another "
                                      f"n_envs or buffer_size?)")
            target[...] = arr
    if not 0 <= info["pos"] <= rb.buffer_size:
        raise CheckpointError(f"{p}: replay buffer position {info['pos']} outside the buffer")
    rb.pos, rb.full = info["pos"], info["full"]


def legacy_stats(zip_path: Path, trust: bool) -> NormalizationStats | None:
    """The statistics of an older run's ``<stem>_vecnormalize.pkl`` beside ``zip_path``: a
    pickle, so refused unless ``trust``; None if there is none."""
    pkl = zip_path.with_name(f"{zip_path.stem}_vecnormalize.pkl")
    if not pkl.is_file():
        return None
    if not trust:
        raise CheckpointError(
            f"{pkl}: VecNormalize statistics stored as a Python pickle (written by an older "
            f"washout-gym), which runs code from the file when loaded; refused. Load it only "
            f"if you trust the file (`--trust-checkpoint` / trust=True); runs made now keep "
            f"the statistics as arrays inside the checkpoint")
    import pickle

    try:
        with open(pkl, "rb") as fh:
            vn = pickle.load(fh)  # noqa: S301 - explicitly trusted by the caller
        return NormalizationStats.of(vn)
    except Exception as exc:
        raise CheckpointError(f"{pkl}: VecNormalize statistics are unreadable: "
                              f"{type(exc).__name__}: {quote(str(exc))}") from None
