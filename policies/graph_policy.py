"""A node-scoring MaskablePPO policy over the plan graph observation (``max_edges > 0``).

``MaskablePPO(PlanGraphPolicy, env, policy_kwargs=dict(num_schemas=len(env.layout.schemas)))``
trains it; no weight depends on ``max_nodes``, ``max_edges``, ``max_props``,
``max_deadlines`` or the number of robots, so :func:`resize` runs a trained model on another
layout (bigger plans) with the same weights. The other layout must keep the action schemas
in the same order (pass ``schemas=`` from the training layout).
"""

from __future__ import annotations

import io
import math
from typing import Any, Dict, NamedTuple, Optional, Tuple, Type, Union

import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

#: node columns besides the schema and owner one-hots: present, kind (3), status (3),
#: failed before (the first 8), then probability, two slacks, duration, mask (the last 5)
_HEAD_COLUMNS, _TAIL_COLUMNS = 8, 5
#: ``edge_attr`` columns (see DispatchEnv's Observation Space)
_EDGE_ATTR = 7
#: the relations: (direction, label), forward or backward along edges of the three labels
_RELATIONS = 6
#: an edge's attributes in its messages: tanh lb, tanh ub, ub finite, same owner
_MESSAGE_ATTR = 4
#: per node and relation: the mean attributes of its edges, and log(1 + their number)
_EDGE_CONTEXT = _RELATIONS * (_MESSAGE_ATTR + 1)
_NEG = -1e8  # the logit of a node that is not there (a masked action's, as in sb3_contrib)


def _mlp(sizes, activation_fn: Type[nn.Module]) -> nn.Sequential:
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(activation_fn())
    return nn.Sequential(*layers)


class _Graph(NamedTuple):
    """A batch of padded plan graphs as one graph of its ``P`` present nodes (padding is
    dropped before any layer runs)."""

    flat: th.Tensor      # (P,) each present node's row in the (B * N) padded rows
    batch: th.Tensor     # (P,) its observation
    senders: th.Tensor   # (2E,) the sender of each edge's forward then backward message
    slots: th.Tensor     # (2E,) where it goes: 6 * receiver + 3 * direction + label
    slot_count: th.Tensor   # (6P, 1) messages per slot, at least 1
    edge_context: th.Tensor  # (P, _EDGE_CONTEXT) per relation: mean attributes, log count
    owned_nodes: th.Tensor  # (K,) the present nodes with an owner
    group: th.Tensor     # (K,) their (observation, owner) group
    group_size: th.Tensor   # (groups, 1) the size of each group, at least 1
    groups: int          # B * (the largest owner index + 1)


class Features(NamedTuple):
    """What :class:`PlanGraphExtractor` gives the heads."""

    nodes: th.Tensor     # (P, D) the present nodes' embeddings
    graph: th.Tensor     # (B, D) the graph embeddings
    index: _Graph
    shape: Tuple[int, int]  # (B, N)


class _Round(nn.Module):
    """One round of relational message passing (R-GCN style, mean aggregation).

    A node receives along each of its edges, forward (from the source) and backward (from the
    target), the message ``W_r h_sender + U_r a_edge`` of the edge's relation ``r``
    (direction and label: six relations, each with its own weights; ``a``: the edge's tanh
    lb, tanh ub, ub-finite and same-owner features). Messages are averaged per relation,
    computed as ``W_r mean(h_sender) + U_r mean(a)`` (the same thing, for linear messages,
    with one gather and one scatter per round). With the node's embedding, log(1 + messages
    per relation) and ``V mean(h)`` over the nodes of the node's owner, a two-layer MLP makes
    a residual update, then LayerNorm."""

    def __init__(self, dim: int, activation_fn: Type[nn.Module]):
        super().__init__()
        # one Linear on [h, relations (6 * dim), team, edge context], applied piece by piece
        self.inputs = nn.Linear((2 + _RELATIONS) * dim + _EDGE_CONTEXT, dim)
        self.act = activation_fn()
        self.output = nn.Linear(dim, dim)
        self.norm = nn.LayerNorm(dim)

    def forward(self, h: th.Tensor, g: _Graph) -> th.Tensor:
        p, d = h.shape
        w = self.inputs.weight
        relations = h.new_zeros(_RELATIONS * p, d).index_add_(0, g.slots,
                                                              h.index_select(0, g.senders))
        relations = (relations / g.slot_count).view(p, _RELATIONS * d)
        r = (1 + _RELATIONS) * d                  # the columns: h, relations, team, context
        x = th.addmm(self.inputs.bias, h, w[:, :d].t()) + relations @ w[:, d:r].t() \
            + g.edge_context @ w[:, r + d:].t()
        if g.owned_nodes.numel():
            sums = h.new_zeros(g.groups, d).index_add_(0, g.group,
                                                       h.index_select(0, g.owned_nodes))
            team = ((sums / g.group_size) @ w[:, r:r + d].t()).index_select(0, g.group)
            x = x.index_add(0, g.owned_nodes, team)
        return self.norm(h + self.output(self.act(x)))


class PlanGraphExtractor(BaseFeaturesExtractor):
    """Node and graph embeddings of the plan graph observation (the features of
    :class:`PlanGraphPolicy`; ``features_dim`` is ``hidden_dim``, the graph embedding's).

    :param observation_space: DispatchEnv's Dict with ``max_edges > 0`` (``nodes``, ``clock``,
        ``deadlines``, ``edges``, ``edge_attr``, ``owner``, and, read when present, ``rank``
        and ``alarms``), optionally with the parallel env's ``owned`` (and ``agent``, not
        read); ``action_mask`` is not read either (the mask is a column of ``nodes``, and
        MaskablePPO applies it to the logits).
    :param num_schemas: the layout's number of action schemas (the owner one-hot's width is
        what is left of the node features, read per call).
    :param hidden_dim: the width of every embedding.
    :param rounds: message passing rounds.
    :param owned: whether ``owned`` is a node feature (None: when the space has it).
    :param activation_fn: the activation.
    """

    def __init__(self, observation_space: spaces.Dict, num_schemas: int, hidden_dim: int = 64,
                 rounds: int = 2, owned: Optional[bool] = None,
                 activation_fn: Type[nn.Module] = nn.ReLU):
        needed = {"nodes", "clock", "deadlines", "edges", "edge_attr", "owner"}
        if not isinstance(observation_space, spaces.Dict) or \
                not needed <= set(observation_space.spaces):
            raise ValueError("PlanGraphPolicy needs the plan graph observation: a Dict with "
                             f"{sorted(needed)} (build the env with max_edges > 0)")
        super().__init__(observation_space, features_dim=hidden_dim)
        width = observation_space["nodes"].shape[-1]
        if width < _HEAD_COLUMNS + num_schemas + _TAIL_COLUMNS:
            raise ValueError(f"nodes have {width} features, fewer than the "
                             f"{_HEAD_COLUMNS + num_schemas + _TAIL_COLUMNS} of "
                             f"num_schemas={num_schemas}")
        if observation_space["edge_attr"].shape[-1] != _EDGE_ATTR:
            raise ValueError(f"edge_attr must have {_EDGE_ATTR} columns")
        self.owned = "owned" in observation_space.spaces if owned is None else bool(owned)
        if self.owned and "owned" not in observation_space.spaces:
            raise ValueError("owned=True, but the observation has no 'owned' key")
        self.num_schemas = num_schemas
        # the expected-time rank and the alarms: read when the space has them (models saved
        # before they were observed keep their architecture)
        self.ranked = "rank" in observation_space.spaces
        self.alarms = observation_space["alarms"].shape[-1] \
            if "alarms" in observation_space.spaces else 0
        node_in = (_HEAD_COLUMNS + num_schemas + _TAIL_COLUMNS + int(self.owned)
                   + int(self.ranked))
        d = hidden_dim
        self.encoder = _mlp([node_in, d, d], activation_fn)
        self.rounds = nn.ModuleList(_Round(d, activation_fn) for _ in range(rounds))
        self.deadline = _mlp([1, d // 2, d // 2], activation_fn)
        self.context = _mlp([3 + self.alarms + d, d, d], activation_fn)
        pooled = 2 * d * (2 if self.owned else 1)
        self.readout = _mlp([pooled + d, d, d], activation_fn)

    def _node_input(self, obs: Dict[str, th.Tensor], g: _Graph) -> th.Tensor:
        """The present nodes' features: the ``nodes`` rows without the owner one-hot (its
        width is what the schemas and the fixed columns leave), and ``owned``."""
        nodes = obs["nodes"]
        nodes = nodes.reshape(-1, nodes.shape[-1]).index_select(0, g.flat)
        robots = nodes.shape[-1] - _HEAD_COLUMNS - self.num_schemas - _TAIL_COLUMNS
        parts = [nodes[:, :_HEAD_COLUMNS + self.num_schemas],
                 nodes[:, _HEAD_COLUMNS + self.num_schemas + robots:]]
        for key, used in (("owned", self.owned), ("rank", self.ranked)):
            if used:
                parts.append(obs[key].reshape(-1, 1).index_select(0, g.flat))
        return th.cat(parts, dim=-1)

    @staticmethod
    def _graph(obs: Dict[str, th.Tensor], present: th.Tensor) -> _Graph:
        b, n = present.shape
        flat = present.reshape(-1).nonzero(as_tuple=True)[0]
        p = len(flat)
        position = th.full((b * n,), -1, dtype=th.long, device=flat.device)
        position[flat] = th.arange(p, device=flat.device)
        attr = obs["edge_attr"]
        batch, row = (attr[..., 0] > 0.5).nonzero(as_tuple=True)
        ends = obs["edges"][batch, row].long()
        src, tgt = position[batch * n + ends[:, 0]], position[batch * n + ends[:, 1]]
        keep = (src >= 0) & (tgt >= 0)       # an edge of a node that is not there: dropped
        if not bool(keep.all()):
            batch, row, src, tgt = batch[keep], row[keep], src[keep], tgt[keep]
        a = attr[batch, row]
        owner = obs["owner"].reshape(-1).index_select(0, flat).long()
        same = ((owner[src] == owner[tgt]) & (owner[src] >= 0)).to(a.dtype)
        label = a[:, 1:4].argmax(-1)
        senders = th.cat([src, tgt])
        slots = th.cat([6 * tgt + label, 6 * src + 3 + label])   # see _Graph
        count = a.new_zeros(_RELATIONS * p).index_add_(0, slots, a.new_ones(len(slots)))
        slot_count = count.clamp(min=1).unsqueeze(-1)
        message_attr = th.cat([a[:, 4:], same.unsqueeze(-1)], dim=-1).repeat(2, 1)
        attr_mean = a.new_zeros(_RELATIONS * p, _MESSAGE_ATTR).index_add_(
            0, slots, message_attr) / slot_count
        edge_context = th.cat([attr_mean, th.log1p(count).unsqueeze(-1)], dim=-1)
        node_batch = flat // n
        owned_nodes = (owner >= 0).nonzero(as_tuple=True)[0]
        robots = max(int(owner.max()) + 1, 1) if p else 1
        group = node_batch[owned_nodes] * robots + owner[owned_nodes]
        size = a.new_zeros(b * robots).index_add_(0, group, a.new_ones(len(group)))
        size = size.clamp_(min=1).unsqueeze(-1)
        return _Graph(flat, node_batch, senders, slots, slot_count,
                      edge_context.view(p, _EDGE_CONTEXT), owned_nodes,
                      group, size, b * robots)

    @staticmethod
    def _pool(h: th.Tensor, mask: th.Tensor) -> th.Tensor:
        """Masked mean and max over axis 1 (zeros where nothing is in the mask)."""
        m = mask.unsqueeze(-1)
        count = m.sum(1)
        mean = (h * m).sum(1) / count.clamp(min=1)
        top = h.masked_fill(~m, -math.inf).max(1).values
        return th.cat([mean, th.where(count > 0, top, th.zeros_like(top))], dim=-1)

    def _context(self, obs: Dict[str, th.Tensor]) -> th.Tensor:
        deadlines = obs["deadlines"]
        known = deadlines > -1.0 + 1e-6           # not padding, not long passed
        nearest = th.where(deadlines >= 0, deadlines, th.full_like(deadlines, 10.0)).min(-1)
        count = th.log1p(known.sum(-1).to(deadlines.dtype))
        summary = self._pool(self.deadline(deadlines.unsqueeze(-1)), known)
        parts = [obs["clock"].reshape(-1, 1), nearest.values.unsqueeze(-1), count.unsqueeze(-1)]
        if self.alarms:
            parts.append(obs["alarms"].reshape(-1, self.alarms))
        return self.context(th.cat(parts + [summary], dim=-1))

    def forward(self, obs: Dict[str, th.Tensor]) -> Features:  # type: ignore[override]
        present = obs["nodes"][..., 0] > 0.5          # (B, N)
        b, n = present.shape
        g = self._graph(obs, present)
        h = self.encoder(self._node_input(obs, g))
        for layer in self.rounds:
            h = layer(h, g)
        dense = h.new_zeros(b * n, h.shape[1]).index_copy(0, g.flat, h).view(b, n, -1)
        pooled = [self._pool(dense, present)]
        if self.owned:
            pooled.append(self._pool(dense, present & (obs["owned"] > 0.5)))
        graph = self.readout(th.cat(pooled + [self._context(obs)], dim=-1))
        return Features(h, graph, g, (b, n))


class _Heads(nn.Module):
    """The policy's "mlp_extractor": the node logits and the WAIT and REPAIR logits (the
    actor's latent is the logits; the action net is the identity), and the critic's latent."""

    def __init__(self, dim: int, activation_fn: Type[nn.Module]):
        super().__init__()
        self.latent_dim_pi = 0  # not fixed: max_nodes + 2 logits
        self.latent_dim_vf = dim
        # the node score's first layer on [node; graph], split as W_n node + W_g graph
        self.node_in = nn.Linear(dim, dim)
        self.graph_in = nn.Linear(dim, dim, bias=False)
        self.node_score = nn.Sequential(activation_fn(), nn.Linear(dim, 1))
        self.global_score = _mlp([dim, dim, 2], activation_fn)
        self.critic = nn.Sequential(nn.Linear(dim, dim), activation_fn())

    def forward_actor(self, features: Features) -> th.Tensor:
        g, (b, n) = features.index, features.shape
        hidden = self.node_in(features.nodes) + self.graph_in(features.graph).index_select(
            0, g.batch)
        scores = self.node_score(hidden).squeeze(-1)
        nodes = scores.new_full((b * n,), _NEG).index_copy(0, g.flat, scores).view(b, n)
        return th.cat([nodes, self.global_score(features.graph)], dim=-1)

    def forward_critic(self, features: Features) -> th.Tensor:
        return self.critic(features.graph)

    def forward(self, features: Features) -> Tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)


class PlanGraphPolicy(MaskableActorCriticPolicy):
    """A MaskablePPO policy that scores plan nodes with a graph network.

    The network (:class:`PlanGraphExtractor`, then the heads):

    1. A shared MLP encodes each node's features: the ``nodes`` row without its owner one-hot
       (present, kind, status, failed before, schema one-hot, probability, slacks, duration,
       mask), its ``rank`` by expected time, and ``owned`` for the multi-agent env's
       per-agent observation.
    2. ``rounds`` rounds of message passing along the ``edges`` (padding rows dropped by the
       ``edge_attr`` present flag) in both directions: along an edge of relation ``r`` (its
       label and direction, six relations), the message ``W_r h_sender + U_r a``, ``a`` the
       edge's tanh bounds, whether its upper bound is finite and whether both ends have the
       same ``owner``; messages are averaged per receiver and relation. Each node also gets
       the mean embedding of its owner's nodes. A residual two-layer MLP of all that and
       LayerNorm update the node. Nodes that are not present are dropped before the first
       layer (the network only computes on the present nodes).
    3. The graph embedding: an MLP of the masked mean and max of the node embeddings (and of
       the agent's own nodes', with ``owned``) and a context of the clock, the ``alarms``
       (the plan broke, a replanning trigger) and a permutation-invariant summary of the
       ``deadlines`` (nearest one ahead, how many, and the mean and max of a per-deadline
       MLP).
    4. One logit per node from its embedding and the graph embedding (an MLP with shared
       weights; nodes not present get -1e8), the WAIT and REPAIR logits from the graph
       embedding (an MLP); the value from the graph embedding (a layer, then SB3's
       ``value_net``).

    It is SB3's actor-critic structure with a graph network in it: the features extractor
    is :class:`PlanGraphExtractor`, the "mlp_extractor" gives the logits as the actor's
    latent (the action net is the identity) and the critic's latent, so MaskablePPO's
    ``forward``, ``evaluate_actions``, ``get_distribution`` and ``predict_values`` run
    unchanged, with the action mask applied to the logits as usual.

    No weight depends on ``max_nodes``, ``max_edges``, ``max_props``, ``max_deadlines`` or the
    number of robots (``beliefs``, ``fluents`` and ``agent`` are not read), so the same
    weights run on any layout with the same schemas (:func:`resize`).

    :param observation_space: the plan graph observation (DispatchEnv with ``max_edges > 0``,
        or the parallel env's per-agent ``observation``).
    :param action_space: ``Discrete(max_nodes + 2)``.
    :param lr_schedule: learning rate schedule.
    :param num_schemas: ``len(layout.schemas)``.
    :param hidden_dim: embedding width.
    :param rounds: message passing rounds.
    :param owned: read ``owned`` as a node feature (None: when the space has it).
    :param activation_fn: activation of every MLP.
    :param ortho_init: SB3's orthogonal initialisation (the score layers get gain 0.01).
    :param normalize_images, optimizer_class, optimizer_kwargs: as in SB3.
    """

    def __init__(self, observation_space: spaces.Dict, action_space: spaces.Discrete,
                 lr_schedule: Schedule, num_schemas: int, hidden_dim: int = 64,
                 rounds: int = 2, owned: Optional[bool] = None,
                 activation_fn: Type[nn.Module] = nn.ReLU, ortho_init: bool = True,
                 normalize_images: bool = True,
                 optimizer_class: Type[th.optim.Optimizer] = th.optim.Adam,
                 optimizer_kwargs: Optional[Dict[str, Any]] = None):
        nodes = observation_space["nodes"] if isinstance(observation_space, spaces.Dict) \
            and "nodes" in observation_space.spaces else None
        if not isinstance(action_space, spaces.Discrete) or nodes is None or \
                int(action_space.n) != nodes.shape[0] + 2:
            raise ValueError("PlanGraphPolicy needs Discrete(max_nodes + 2) actions over the "
                             "nodes of a DispatchEnv observation")
        super().__init__(observation_space, action_space, lr_schedule,
                         activation_fn=activation_fn, ortho_init=ortho_init,
                         features_extractor_class=PlanGraphExtractor,
                         features_extractor_kwargs=dict(num_schemas=num_schemas,
                                                        hidden_dim=hidden_dim, rounds=rounds,
                                                        owned=owned,
                                                        activation_fn=activation_fn),
                         normalize_images=normalize_images, optimizer_class=optimizer_class,
                         optimizer_kwargs=optimizer_kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = _Heads(self.features_dim, self.activation_fn)

    def _build(self, lr_schedule: Schedule) -> None:
        self._build_mlp_extractor()
        self.action_net = nn.Identity()  # the heads give the logits
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)
        if self.ortho_init:
            for module, gain in ((self.features_extractor, math.sqrt(2)),
                                 (self.mlp_extractor, math.sqrt(2)), (self.value_net, 1.0)):
                module.apply(lambda m, gain=gain: self.init_weights(m, gain=gain))
            for layer in (self.mlp_extractor.node_score[-1], self.mlp_extractor.global_score[-1]):
                self.init_weights(layer, gain=0.01)  # a near-uniform initial policy
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1),
                                              **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> Dict[str, Any]:
        data = super()._get_constructor_parameters()
        for key in ("net_arch", "features_extractor_class", "features_extractor_kwargs"):
            data.pop(key, None)
        kwargs = dict(self.features_extractor_kwargs)
        kwargs["owned"] = self.features_extractor.owned
        data.update(kwargs)
        return data


def resize(model: Union[BaseAlgorithm, PlanGraphPolicy], observation_space: spaces.Dict,
           action_space: spaces.Discrete, env=None) -> Union[BaseAlgorithm, PlanGraphPolicy]:
    """The same weights on other spaces (another layout: more nodes, edges, robots, ...).

    :param model: a MaskablePPO model with a :class:`PlanGraphPolicy`, or the policy.
    :param observation_space: the new env's observation space.
    :param action_space: the new env's action space.
    :param env: for a model: the env to attach (its spaces must be these), as in ``load``.
    :return: a new model (or policy); ``model`` is unchanged. Whether ``owned`` is read stays
        as it was trained.
    """
    if isinstance(model, BasePolicy):
        params = {**model._get_constructor_parameters(), "observation_space": observation_space,
                  "action_space": action_space}
        policy = type(model)(**params).to(model.device)
        policy.load_state_dict(model.state_dict())
        policy.set_training_mode(model.training)
        return policy
    if not isinstance(model.policy, PlanGraphPolicy):
        raise TypeError("resize needs a model with a PlanGraphPolicy")
    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    kwargs = {**model.policy_kwargs, "owned": model.policy.features_extractor.owned}
    return type(model).load(buffer, env=env, device=model.device, custom_objects={
        "observation_space": observation_space, "action_space": action_space,
        "policy_kwargs": kwargs, "_last_obs": None})


__all__ = ["PlanGraphExtractor", "PlanGraphPolicy", "resize"]
