"""BenchMARL's MADDPG with openai/maddpg's actor regulariser, our ``LearnerConfig.policy_reg``.

openai/maddpg (``maddpg/trainer/maddpg.py``) adds ``p_reg * mean(pre-activation^2)`` to the
actor's loss; BenchMARL's MADDPG (TorchRL's ``DDPGLoss``) has no such term. On this task an
actor without it drives tanh into saturation and the fleet circles on its start line (f1
0.26; studies/learning/README.md), so an honest comparison of BenchMARL's MADDPG with ours
needs the one stabiliser BenchMARL lacks. Nothing else changes::

    algorithm = RegularisedMaddpgConfig(**dataclasses.asdict(MaddpgConfig.get_from_yaml()), policy_reg=0.01)

The term is taken on the pre-tanh output, the ``param`` that BenchMARL's ``TanhDelta``
squashes into the action box (``use_tanh_mapping``, BenchMARL's default), as ours is.
``own_q=True`` also swaps BenchMARL's actor objective for openai/maddpg's (and ours), so the
comparison can tell the two apart (studies/benchmarl/README.md, "An independent MADDPG").
Optional, like runner.benchmarl_task: it needs the ``[benchmarl]`` extra.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

try:  # the optional extra
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.algorithms.maddpg import Maddpg
    from torchrl.objectives import DDPGLoss, ValueEstimators
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("studies/benchmarl/regularised_maddpg.py needs BenchMARL: pip install -e '.[benchmarl]'") from err


class RegularisedDDPGLoss(DDPGLoss):
    """TorchRL's DDPG loss whose actor loss adds ``policy_reg * mean(param^2)``, and optionally
    takes openai/maddpg's actor objective (``own_q``)."""

    # TorchRL looks its network attributes up in the class's own annotations
    __annotations__ = dict(DDPGLoss.__annotations__)

    def __init__(self, *args, param_key, action_key, policy_reg: float, own_q: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.param_key, self.action_key, self.policy_reg, self.own_q = param_key, action_key, policy_reg, own_q

    def loss_actor(self, tensordict):
        # DDPGLoss.loss_actor with its "mean" reduction; BenchMARL's MADDPG samples uniformly,
        # so there are no priority weights to apply
        td = tensordict.select(*self.actor_in_keys, *self.value_exclusive_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network):
            td = self.actor_network(td)
        reg = self.policy_reg * td.get(self.param_key).pow(2).mean()
        if not self.own_q:  # every agent's action from its current policy, the mean of every agent's Q
            with self._cached_detached_value_params.to_module(self.value_network):
                td = self.value_network(td)
            return -td.get(self.tensor_keys.state_action_value).squeeze(-1).mean() + reg, {}
        # agent i's loss is -Q_i with its own current action and the others' replayed ones
        current, replayed = td.get(self.action_key), tensordict.get(self.action_key).detach()  # (*B, n, act)
        n = current.shape[-2]
        own = torch.eye(n, dtype=current.dtype, device=current.device).view(n, *[1] * (current.dim() - 2), n, 1)
        variants = td.exclude(self.action_key).expand(n, *td.batch_size).clone()
        variants.set(self.action_key, replayed * (1 - own) + current * own)  # (n, *B, n, act)
        with self._cached_detached_value_params.to_module(self.value_network):
            variants = self.value_network(variants)
        q = variants.get(self.tensor_keys.state_action_value).squeeze(-1)  # (n, *B, n): variant, ..., agent
        return -torch.diagonal(q, dim1=0, dim2=-1).mean() + reg, {}


class RegularisedMaddpg(Maddpg):
    """BenchMARL's MADDPG whose loss is :class:`RegularisedDDPGLoss`."""

    def __init__(self, policy_reg: float, own_q: bool, **kwargs):
        super().__init__(**kwargs)
        self.policy_reg, self.own_q = policy_reg, own_q

    def _get_loss(self, group, policy_for_loss, continuous):
        plain, delayed = super()._get_loss(group, policy_for_loss, continuous)  # its keys and checks
        loss = RegularisedDDPGLoss(actor_network=policy_for_loss, value_network=self.get_value_module(group),
                                   delay_value=self.delay_value, loss_function=self.loss_function,
                                   param_key=(group, "param"), action_key=(group, "action"),
                                   policy_reg=self.policy_reg, own_q=self.own_q)
        loss.set_keys(**{k: getattr(plain.tensor_keys, k) for k in
                         ("state_action_value", "reward", "priority", "done", "terminated")})
        loss.make_value_estimator(ValueEstimators.TD0, gamma=self.experiment_config.gamma)
        return loss, delayed


@dataclass
class RegularisedMaddpgConfig(MaddpgConfig):
    """MaddpgConfig plus ``policy_reg`` and ``own_q`` (0 and False are BenchMARL's MADDPG).

    ``own_q``: openai/maddpg's actor update (and ours): agent i ascends its own Q_i, with its
    own action from its current policy and the other agents' actions from the replayed
    sample. BenchMARL's (False) recomputes every agent's action from its current policy and
    ascends the mean of every agent's Q, so each actor also follows the other agents' critics.
    """

    policy_reg: float = 0.0
    own_q: bool = False

    def __post_init__(self) -> None:
        if not self.policy_reg >= 0:
            raise ValueError(f"policy_reg must be >= 0, got {self.policy_reg!r}")

    @staticmethod
    def associated_class():
        return RegularisedMaddpg
