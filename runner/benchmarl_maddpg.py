"""BenchMARL's MADDPG with openai/maddpg's actor regulariser, our ``LearnerConfig.policy_reg``.

openai/maddpg (``maddpg/trainer/maddpg.py``) adds ``p_reg * mean(pre-activation^2)`` to the
actor's loss; BenchMARL's MADDPG (TorchRL's ``DDPGLoss``) has no such term. On this task an
actor without it drives tanh into saturation and the fleet circles on its start line (f1
0.26; docs/model.md, "Learning"), so an honest comparison of BenchMARL's MADDPG with ours
needs the one stabiliser BenchMARL lacks. Nothing else changes::

    algorithm = RegularisedMaddpgConfig(**dataclasses.asdict(MaddpgConfig.get_from_yaml()), policy_reg=0.01)

The term is taken on the pre-tanh output, the ``param`` that BenchMARL's ``TanhDelta``
squashes into the action box (``use_tanh_mapping``, BenchMARL's default), as ours is.
Optional, like runner.benchmarl_task: it needs the ``[benchmarl]`` extra.
"""

from __future__ import annotations

from dataclasses import dataclass

try:  # the optional extra
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.algorithms.maddpg import Maddpg
    from torchrl.objectives import DDPGLoss, ValueEstimators
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("runner.benchmarl_maddpg needs BenchMARL: pip install -e '.[benchmarl]'") from err


class RegularisedDDPGLoss(DDPGLoss):
    """TorchRL's DDPG loss whose actor loss adds ``policy_reg * mean(param^2)``."""

    # TorchRL looks its network attributes up in the class's own annotations
    __annotations__ = dict(DDPGLoss.__annotations__)

    def __init__(self, *args, param_key, policy_reg: float, **kwargs):
        super().__init__(*args, **kwargs)
        self.param_key, self.policy_reg = param_key, policy_reg

    def loss_actor(self, tensordict):
        # DDPGLoss.loss_actor with its "mean" reduction; BenchMARL's MADDPG samples uniformly,
        # so there are no priority weights to apply
        td = tensordict.select(*self.actor_in_keys, *self.value_exclusive_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network):
            td = self.actor_network(td)
        with self._cached_detached_value_params.to_module(self.value_network):
            td = self.value_network(td)
        loss = -td.get(self.tensor_keys.state_action_value).squeeze(-1).mean()
        return loss + self.policy_reg * td.get(self.param_key).pow(2).mean(), {}


class RegularisedMaddpg(Maddpg):
    """BenchMARL's MADDPG whose loss is :class:`RegularisedDDPGLoss`."""

    def __init__(self, policy_reg: float, **kwargs):
        super().__init__(**kwargs)
        self.policy_reg = policy_reg

    def _get_loss(self, group, policy_for_loss, continuous):
        plain, delayed = super()._get_loss(group, policy_for_loss, continuous)  # its keys and checks
        loss = RegularisedDDPGLoss(actor_network=policy_for_loss, value_network=self.get_value_module(group),
                                   delay_value=self.delay_value, loss_function=self.loss_function,
                                   param_key=(group, "param"), policy_reg=self.policy_reg)
        loss.set_keys(**{k: getattr(plain.tensor_keys, k) for k in
                         ("state_action_value", "reward", "priority", "done", "terminated")})
        loss.make_value_estimator(ValueEstimators.TD0, gamma=self.experiment_config.gamma)
        return loss, delayed


@dataclass
class RegularisedMaddpgConfig(MaddpgConfig):
    """MaddpgConfig plus ``policy_reg`` (0 is BenchMARL's MADDPG)."""

    policy_reg: float = 0.0

    def __post_init__(self) -> None:
        if not self.policy_reg >= 0:
            raise ValueError(f"policy_reg must be >= 0, got {self.policy_reg!r}")

    @staticmethod
    def associated_class():
        return RegularisedMaddpg
