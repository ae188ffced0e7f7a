"""Small harnesses that run inside the student's process, for checks that need many calls or state.

They are library code (trusted), called by checks with ``student.run("rlcourse.grading.probes:NAME", ...)``
and given the student's functions as ``wire.student_ref(name)``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def sample_actions(policy: Callable, q: np.ndarray, epsilon: float, n: int, seed: int) -> np.ndarray:
    """``n`` successive actions of ``policy(q, epsilon, rng)`` drawn with one Generator seeded ``seed``."""
    rng = np.random.default_rng(seed)
    actions = np.empty(n, dtype=np.int64)
    for i in range(n):
        a = policy(np.array(q, copy=True), epsilon, rng)
        if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
            raise TypeError(f"epsilon_greedy must return an int action, it returned {a!r}")
        actions[i] = a
    return actions


def sarsa_steps(
    rbf_features: Callable,
    q_values: Callable,
    epsilon_greedy: Callable,
    sarsa_update: Callable,
    obs: np.ndarray,
    reward: np.ndarray,
    terminated: np.ndarray,
    updates: np.ndarray,
    follows: np.ndarray,
    seeds: np.ndarray,
    weights: np.ndarray,
    phi: np.ndarray,
    action: np.ndarray,
    centers: np.ndarray,
    widths: np.ndarray,
    epsilon: float,
    alpha: float,
    gamma: float,
) -> list:
    """ex1's four functions at a batch of steps (row n of ``obs`` ... ``seeds`` is step n), their raw values
    ``[φ', Q, a', w' or None]`` per step: φ' = rbf_features(obs[n], centers, widths), Q = q_values(w, φ'),
    a' = epsilon_greedy(Q, ε, default_rng(seeds[n])) and, where ``updates[n]``,
    w' = sarsa_update(w, φ, a, reward[n], φ', a', terminated[n], α, γ).

    Where ``follows[n]`` (step n continues step n-1's run), w, φ and a are step n-1's own values here: its
    weights after its update, its features and its action, so that a batch holds no value of the reference's
    but those of each run's first step (the k-th step that does not follow takes ``weights[k]``, ``phi[k]``,
    ``action[k]``). The checker builds every other input and judges every value (the learning loop, its
    environment and its random streams stay in its process)."""
    values, k = [], 0
    w_after = features_before = action_before = None
    for n in range(len(obs)):
        if follows[n]:  # copies: a function that writes into its arguments cannot change a value already given
            w, phi_n, a_n = _copy(w_after), _copy(features_before), action_before
        else:
            w, phi_n, a_n = np.array(weights[k]), np.array(phi[k]), int(action[k])
            k += 1
        features = rbf_features(np.array(obs[n]), centers, widths)
        q = q_values(w, features)
        a = epsilon_greedy(q, epsilon, np.random.default_rng(int(seeds[n])))
        updated = (
            sarsa_update(w, phi_n, a_n, float(reward[n]), features, a, bool(terminated[n]), alpha, gamma)
            if updates[n]
            else None
        )
        values.append([features, q, a, updated])
        w_after, features_before, action_before = (updated if updates[n] else w), features, a
    return values


def _copy(value):
    return value.copy() if isinstance(value, np.ndarray) else value


def chain_common(j: int) -> dict:
    """An argument of :func:`call_chain` that stands for ``common[j]`` (sent once, however many calls take it)."""
    return {"__common__": j}


def call_chain(calls: list, common: list = ()) -> list:
    """``[fn(*args) for fn, args in calls]``: the values of several calls of the student's functions, in one
    request; an argument :func:`chain_common` ``(j)`` is ``common[j]``. Nothing else happens here: the checker
    builds every argument and gets every value back to judge."""

    def resolve(a):
        if type(a) is dict and a.keys() == {"__common__"}:
            j = a["__common__"]
            if type(j) is int and 0 <= j < len(common):
                return common[j]
        return a

    return [fn(*map(resolve, args)) for fn, args in calls]


# ---------------------------------------------------------------- ex2: the TD loss and its gradients
# Only raw outputs of the student's functions leave these: the tabular limit, A-split and the loss's derivatives
# are computed in the checker (rlcourse.grading.harness_ex2). torch must be in the exercise's `preload`.


def state_value_gradient(q_gradient: Callable) -> Callable:
    """A linear-V gradient ``(w, x, reward, x_next, terminated, gamma)`` made from a linear-Q one.

    v(s | w) = w · x(s) is Q(s, a | w) with a single action: weights of shape (1, J), a = a' = 0.
    """

    def gradient_v(w, x, reward, x_next, terminated, gamma):
        w = np.asarray(w, dtype=float)
        grad = np.asarray(q_gradient(w[None, :], x, 0, reward, x_next, 0, terminated, gamma), dtype=float)
        if grad.shape != (1, len(w)):
            raise ValueError(
                f"with weights of shape (1, {len(w)}) the gradient must have shape (1, {len(w)}), "
                f"it has shape {grad.shape}"
            )
        return grad[0]

    return gradient_v


def _loss_value(loss) -> float:
    import torch

    if not isinstance(loss, torch.Tensor) or loss.numel() != 1:
        raise TypeError(
            f"semi_gradient_loss must return a torch tensor with one element (a scalar loss), "
            f"it returned {type(loss).__name__}"
            + (f" of shape {tuple(loss.shape)}" if isinstance(loss, torch.Tensor) else "")
        )
    return float(loss.detach().reshape(()))


def _value_and_autograd(loss, w) -> tuple[float, np.ndarray]:
    """The loss's value and ∂loss/∂w by autograd (zeros when the loss does not depend on w at all); a graph cannot
    cross the wire, so backward() runs here."""
    value = _loss_value(loss)
    if loss.requires_grad:
        loss.reshape(()).backward()
        if w.grad is not None:
            return value, w.grad.numpy().copy()
    return value, np.zeros(w.shape)


def loss_gradients(
    loss_fn: Callable,
    weights: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    phi_next: np.ndarray,
    action_next: int,
    terminated: bool,
    gamma: float,
    points: list = (),
) -> dict:
    """A torch TD loss ``loss_fn(q_sa, q_next, reward, gamma, terminated)`` on the linear model Q(s,a|w) = w_a · φ(s).

    Returns its raw outputs (float64 throughout), for the checker to judge:
        value: the loss;
        autograd: ∂loss/∂w by autograd — the semi-gradient if the target is stopped (zeros if the loss does
            not depend on w at all); a graph cannot cross the wire, so backward() runs here;
        at: the loss's value at each (Q(s,a), Q(s',a')) of ``points``, under ``torch.no_grad()`` (the checker
            takes the derivatives of the value, as if nothing were stopped, from these).
    """
    import torch

    from rlcourse.semi_gradient.gradients import linear_q_pair

    w = torch.tensor(np.asarray(weights, dtype=np.float64), requires_grad=True)
    value, autograd = _value_and_autograd(
        loss_fn(*linear_q_pair(w, phi, action, phi_next, action_next), reward, gamma, terminated), w
    )
    at = []
    with torch.no_grad():
        for a, b in points:
            at.append(
                _loss_value(
                    loss_fn(
                        torch.tensor(float(a), dtype=torch.float64),
                        torch.tensor(float(b), dtype=torch.float64),
                        reward,
                        gamma,
                        terminated,
                    )
                )
            )
    return {"value": value, "autograd": autograd, "at": np.array(at, dtype=float)}


def batch_loss_gradient(
    loss_fn: Callable,
    weights: np.ndarray,
    phi: np.ndarray,
    action: np.ndarray,
    reward: np.ndarray,
    phi_next: np.ndarray,
    action_next: np.ndarray,
    terminated: np.ndarray,
    gamma: float,
) -> dict:
    """``loss_fn`` on a batch of N transitions of the linear model, as in DQN: q_sa, q_next, reward of shape
    (N,) float64 tensors, terminated a (N,) bool tensor. Returns the loss ``value`` and ``autograd`` ∂loss/∂w."""
    import torch

    from rlcourse.semi_gradient.gradients import linear_q_pair

    w = torch.tensor(np.asarray(weights, dtype=np.float64), requires_grad=True)
    loss = loss_fn(
        *linear_q_pair(w, phi, action, phi_next, action_next),
        torch.as_tensor(np.asarray(reward, dtype=np.float64)),
        gamma,
        torch.as_tensor(np.asarray(terminated, dtype=bool)),
    )
    value, autograd = _value_and_autograd(loss, w)
    return {"value": value, "autograd": autograd}


# ---------------------------------------------------------------- ex5: the no-free-lunch average
# Needs rlcourse.no_free_lunch.nfl in the exercise's `preload`.


def nfl_learners() -> dict[str, Callable]:
    """The library learners (:mod:`rlcourse.no_free_lunch.nfl`) that ex5's checks hand to a student's ``nfl_average``, by name."""
    from rlcourse.no_free_lunch import nfl

    return {
        "constant 0": nfl.constant_learner(0),
        "constant 1": nfl.constant_learner(1),
        "majority": nfl.majority_learner,
        "nearest neighbour": nfl.nearest_neighbour_learner,
        "contrarian": nfl.contrarian_learner,
        "mlp": nfl.mlp_learner(hidden=4, steps=100),
        # 2 is no label: their averages are 1/2 x the share of inputs they answer, not the theorem's 1/2
        "abstaining": nfl.abstaining_learner,
        "never right": nfl.constant_learner(2),
    }


def plain_nfl_learner(name: str) -> Callable:
    """A learner of :func:`nfl_learners` as a plain ``learner(train_x (k, n), train_y (k,), test_x (m, n)) -> (m,)``."""
    learners = nfl_learners()
    if name not in learners:
        raise ValueError(f"unknown learner {name!r}; choose one of {sorted(learners)}")
    base = learners[name]

    def learner(train_x, train_y, test_x):
        train_x, test_x = np.asarray(train_x), np.asarray(test_x)
        train_y = np.asarray(train_y).astype(np.int64).reshape(1, -1)  # one labeling, as a batch of one
        return np.asarray(base(train_x, train_y, test_x)).reshape(len(test_x))

    learner.__name__ = name.replace(" ", "_")
    return learner


def recording_learner(learner: str, k: int) -> tuple[Callable, list[np.ndarray]]:
    """A learner of :func:`nfl_learners` (by name) and the list of the training labels it is shown, one entry per
    call in order (-1s where a call's labels were not a 0/1 vector of length ``k``). ex5's checks run it in the
    checker and hand it to the student's ``nfl_average`` as a call-back, so the record cannot be forged."""
    plain = plain_nfl_learner(learner)
    shown: list[np.ndarray] = []

    def recorded(train_x, train_y, test_x):
        labels = np.asarray(train_y).ravel()
        ok = labels.shape == (k,) and np.isin(labels, (0, 1)).all()
        shown.append(labels.astype(np.int8) if ok else np.full(k, -1, np.int8))
        return plain(train_x, train_y, test_x)

    recorded.__name__ = plain.__name__
    return recorded, shown


# ---------------------------------------------------------------- ex4: deep Q-learning
# Needs torch and rlcourse.dqn.core in the exercise's `preload` (QNetwork is built here, in the student's process).
# They only drive the student's loss and return its raw outputs: the checks compare them in the checker.

_TRAINING_NETS: dict = {}


def _q_network(weights: list, obs_dim: int, n_actions: int, reuse: str | None = None, trainable: bool = True):
    """A :class:`rlcourse.dqn.core.QNetwork` (float32) with the given weight matrices and biases, its parameters
    requiring gradients if ``trainable``. ``reuse``: the training loop's, kept under that name between calls and
    given the weights (building one, with its random initialisation, costs a third of an update; so does
    walking its modules for the parameters each time)."""
    import torch

    from rlcourse.dqn.core import QNetwork

    hidden = [np.shape(w)[0] for w in weights[0:-2:2]]
    key = (reuse, obs_dim, n_actions, tuple(hidden))
    net, params = _TRAINING_NETS.get(key, (None, None)) if reuse else (None, None)
    if net is None:
        net = QNetwork(obs_dim, n_actions, hidden)
        params = list(net.parameters())
        if reuse:
            _TRAINING_NETS[key] = net, params
    with torch.no_grad():
        for p, value in zip(params, weights):
            p.grad = None
            p.requires_grad_(trainable)
            p.copy_(torch.as_tensor(np.asarray(value, dtype=np.float32)))
    return net


def dqn_loss_probe(
    loss_fn: Callable, online_weights: list, target_weights: list, batch: dict, gamma: float, shared: bool = False
) -> dict:
    """``loss_fn(q_net, target_net, batch, gamma)`` on two small Q-networks with the given weights, then
    ``loss.backward()``.

    The batch arrives as the training loop passes it: a dict of torch tensors (float32, int64 actions,
    ``terminated`` float 0/1). The target network keeps ``requires_grad=True`` on purpose, so that a target
    computed outside ``torch.no_grad()`` leaves gradients on it; with ``shared`` the target network IS the
    online network (DQN without a target network). Returns raw outputs only (float64 arrays), for the checker:
        value: the loss; online_grads / target_grads: ∂loss/∂parameter of each network (zeros where none;
        target_grads all zeros with ``shared``);
        forward_inputs / output_grads: the input of each forward pass of the online network and ∂loss/∂(its
        output) (zeros where none).
    """

    from rlcourse.dqn.core import batch_to_torch

    obs_dim, n_actions = np.shape(online_weights[0])[1], np.shape(online_weights[-1])[0]
    q_net = _q_network(online_weights, obs_dim, n_actions)
    target_net = q_net if shared else _q_network(target_weights, obs_dim, n_actions)
    outputs: list = []

    def record(module, inputs, output):
        if output.requires_grad:
            output.retain_grad()
        outputs.append((inputs[0], output))

    hook = q_net.register_forward_hook(record)
    try:
        loss = loss_fn(q_net, target_net, batch_to_torch(batch), gamma)
    finally:
        hook.remove()
    value = _loss_value(loss)
    if loss.requires_grad:
        loss.reshape(()).backward()

    def grads(tensors):
        return [np.zeros(t.shape) if t.grad is None else t.grad.detach().numpy().astype(np.float64) for t in tensors]

    online = grads(q_net.parameters())
    target = grads(target_net.parameters()) if not shared else [np.zeros_like(g) for g in online]
    return {
        "value": value,
        "online_grads": online,
        "target_grads": target,
        "forward_inputs": [np.asarray(x.detach(), dtype=np.float64) for x, _ in outputs],
        "output_grads": grads(o for _, o in outputs),
    }


def call_each(fn: Callable, calls: list, method: str | None = None) -> list:
    """``[fn(*args) for args in calls]``, or ``fn.method(*args)`` of a student's object: the raw outputs of
    many calls, in order, for one round trip (e.g. ε at every step, a training phase's pushes or samples)."""
    target = getattr(fn, method) if method else fn
    return [target(*args) for args in calls]


def dqn_loss_gradient(loss_fn: Callable, online_weights: list, target_weights: list, batch: dict, gamma: float) -> dict:
    """One training step's ``loss_fn(q_net, target_net, batch, gamma)`` and ``loss.backward()``, on Q-networks
    with the given weights and the target frozen (``requires_grad=False``) as the training loop has them.

    Returns ``value`` (the loss) and ``grads``: ∂loss/∂w of each online parameter (float32, zeros where none),
    which the checker's optimiser applies (the networks and the optimiser live in the checker's process).
    """
    from rlcourse.dqn.core import batch_to_torch

    obs_dim, n_actions = np.shape(online_weights[0])[1], np.shape(online_weights[-1])[0]
    q_net = _q_network(online_weights, obs_dim, n_actions, reuse="online")
    target_net = _q_network(target_weights, obs_dim, n_actions, reuse="target", trainable=False)
    loss = loss_fn(q_net, target_net, batch_to_torch(batch), gamma)
    value = _loss_value(loss)
    if loss.requires_grad:
        loss.reshape(()).backward()
    return {
        "value": value,
        "grads": [np.zeros(p.shape, np.float32) if p.grad is None else p.grad.numpy() for p in q_net.parameters()],
    }


def call_with_tensors(fn: Callable, *args, **kwargs):
    """``fn`` with every numpy array argument turned into a float64 torch tensor (as the loss passes them)."""
    import torch

    def convert(x):
        return torch.as_tensor(np.asarray(x, dtype=np.float64)) if isinstance(x, np.ndarray) else x

    value = fn(*(convert(a) for a in args), **{k: convert(v) for k, v in kwargs.items()})
    if isinstance(value, torch.Tensor):
        return value.detach().numpy()
    return value


# ---------------------------------------------------------------- ex3: TD(λ) with eligibility traces
# Plain numpy: needs nothing in the exercise's `preload` beyond numpy.


def td_lambda_call(
    update_fn: Callable, params: list, traces: list, grads: list, delta: float, alpha: float, gamma: float, lam: float
) -> dict:
    """One call ``update_fn(params, traces, grads, delta, alpha, gamma, lam)``; returns its raw ``result`` and
    the three input lists as they are after the call (``params``, ``traces``, ``grads``), so that the checker
    can see an update made in place (the wire sends copies: only here are the caller's arrays the student's)."""
    result = update_fn(params, traces, grads, delta, alpha, gamma, lam)
    return {"result": result, "params": params, "traces": traces, "grads": grads}


# ---------------------------------------------------------------- ex7: DDPG's pieces
# Needs torch and rlcourse.car_racing.ddpg in the exercise's `preload` (Actor and Critic are built here, in the
# student's process, from weights the checker sends). Only raw outputs of the student's functions leave these.

_DDPG_NETS: dict = {}


def _ddpg_net(kind: str, weights: list, spec: dict, reuse: str | None = None, trainable: bool = True):
    """A :class:`rlcourse.car_racing.ddpg.Actor` (``kind`` "actor") or ``Critic`` with the given parameters, float32,
    requiring gradients if ``trainable``; ``spec``: ``obs_dim``, ``low``, ``high`` (the action box). ``reuse``:
    kept under that name between calls (the learning check's four networks, one call per update)."""
    import torch

    from rlcourse.car_racing.ddpg import Actor, Critic

    low, high = np.asarray(spec["low"], dtype=np.float64), np.asarray(spec["high"], dtype=np.float64)
    hidden = tuple(int(np.shape(w)[0]) for w in weights[0:-2:2])
    key = (reuse, kind, int(spec["obs_dim"]), len(low), hidden)
    net = _DDPG_NETS.get(key) if reuse else None
    if net is None:
        if kind == "actor":
            net = Actor(int(spec["obs_dim"]), low, high, hidden)
        else:
            net = Critic(int(spec["obs_dim"]), len(low), hidden)
        if reuse:
            _DDPG_NETS[key] = net
    with torch.no_grad():
        for p, value in zip(net.parameters(), weights, strict=True):
            p.grad = None
            p.requires_grad_(trainable)
            p.copy_(torch.as_tensor(np.asarray(value, dtype=np.float32)))
    return net


def _float32(x):
    import torch

    return torch.as_tensor(np.asarray(x, dtype=np.float32))


def _param_grads(net) -> list:
    return [
        np.zeros(p.shape) if p.grad is None else p.grad.detach().numpy().astype(np.float64) for p in net.parameters()
    ]


def _actor_scalar(loss):
    import torch

    if not isinstance(loss, torch.Tensor) or loss.numel() != 1:
        raise TypeError(
            "actor_loss must return a torch tensor with one element (a scalar loss), it returned "
            + (f"a tensor of shape {tuple(loss.shape)}" if isinstance(loss, torch.Tensor) else type(loss).__name__)
        )
    return loss


def soft_update_probe(
    update_fn: Callable,
    target_weights: list,
    online_weights: list,
    tau: float,
    spec: dict,
    kind: str = "critic",
    target_requires_grad: bool = False,
) -> dict:
    """``update_fn(target, online, tau)`` on two networks of ``kind`` with the given weights. Returns the raw
    values of the parameter tensors that ``target`` and ``online`` held BEFORE the call, read after it (a soft
    update that rebinds ``target``'s attributes to new tensors leaves these unchanged), ``returned``: whether the
    call returned something other than None, and ``requires_grad``: each target parameter's flag after the call."""
    target = _ddpg_net(kind, target_weights, spec, trainable=target_requires_grad)
    online = _ddpg_net(kind, online_weights, spec)
    held_target, held_online = list(target.parameters()), list(online.parameters())
    returned = update_fn(target, online, tau)
    return {
        "target": [p.detach().numpy().astype(np.float64) for p in held_target],
        "online": [p.detach().numpy().astype(np.float64) for p in held_online],
        "returned": returned is not None,
        "requires_grad": [bool(p.requires_grad) for p in held_target],
        "grad_fn": [p.grad_fn is not None for p in held_target],
    }


def critic_target_probe(
    target_fn: Callable,
    actor_weights: list,
    critic_weights: list,
    reward,
    next_obs,
    terminated,
    gamma: float,
    spec: dict,
    requires_grad: bool = True,
) -> dict:
    """``target_fn(target_actor, target_critic, reward, next_obs, terminated, gamma)`` on an Actor and a Critic with
    the given weights (requiring gradients if ``requires_grad``, so that a target computed with autograd recording
    shows), the batch as float32 tensors. Returns ``y`` (float64), ``requires_grad`` (whether y carries a graph)."""
    import torch

    target_actor = _ddpg_net("actor", actor_weights, spec, trainable=requires_grad)
    target_critic = _ddpg_net("critic", critic_weights, spec, trainable=requires_grad)
    y = target_fn(target_actor, target_critic, _float32(reward), _float32(next_obs), _float32(terminated), gamma)
    if not isinstance(y, torch.Tensor):
        raise TypeError(f"critic_target must return a torch tensor, it returned {type(y).__name__}")
    return {"y": y.detach().numpy().astype(np.float64), "requires_grad": bool(y.requires_grad)}


def actor_loss_probe(loss_fn: Callable, actor_weights: list, critic_weights: list, obs, spec: dict) -> dict:
    """``loss_fn(actor, critic, obs)`` on an Actor and a Critic with the given weights, both requiring gradients as
    the training loop has them, then ``loss.backward()``. Returns raw outputs (float64) for the checker:
    ``value``, ``actor_grads`` and ``critic_grads`` (∂loss/∂parameter, zeros where none), ``critic_trainable``
    (each critic parameter's requires_grad after the call)."""
    actor = _ddpg_net("actor", actor_weights, spec)
    critic = _ddpg_net("critic", critic_weights, spec)
    loss = _actor_scalar(loss_fn(actor, critic, _float32(obs)))
    value = _loss_value(loss)
    if loss.requires_grad:
        loss.reshape(()).backward()
    return {
        "value": value,
        "actor_grads": _param_grads(actor),
        "critic_grads": _param_grads(critic),
        "critic_trainable": [bool(p.requires_grad) for p in critic.parameters()],
    }


def ddpg_pieces_step(
    target_fn: Callable,
    loss_fn: Callable,
    update_fn: Callable,
    weights: dict,
    batch: dict,
    gamma: float,
    tau: float,
    spec: dict,
) -> dict:
    """One update's worth of the student's three DDPG pieces, as :func:`rlcourse.car_racing.ddpg.ddpg_update_with`
    asks: ``update_fn(target, online, tau)`` on both target networks, then ``y = target_fn(...)`` with them, then
    ``loss_fn(actor, critic, obs)`` and its backward. ``weights``: the four networks' parameters (the checker keeps
    the networks; these are rebuilt from them each call). Returns the raw outputs: the targets' parameters after the
    soft update (float32), y, the actor's loss value and gradients (float32)."""
    import torch

    torch.set_num_threads(1)
    nets = {
        name: _ddpg_net(name.removeprefix("target_"), weights[name], spec, reuse=name, trainable=False)
        for name in ("target_actor", "target_critic")
    }
    actor = _ddpg_net("actor", weights["actor"], spec, reuse="actor")
    critic = _ddpg_net("critic", weights["critic"], spec, reuse="critic")
    update_fn(nets["target_critic"], critic, tau)
    update_fn(nets["target_actor"], actor, tau)
    y = target_fn(
        nets["target_actor"],
        nets["target_critic"],
        _float32(batch["reward"]),
        _float32(batch["next_obs"]),
        _float32(batch["terminated"]),
        gamma,
    )
    if not isinstance(y, torch.Tensor):
        raise TypeError(f"critic_target must return a torch tensor, it returned {type(y).__name__}")
    loss = _actor_scalar(loss_fn(actor, critic, _float32(batch["obs"])))
    value = _loss_value(loss)
    if loss.requires_grad:
        loss.reshape(()).backward()
    grads = [np.zeros(p.shape, np.float32) if p.grad is None else p.grad.numpy().copy() for p in actor.parameters()]
    return {
        "target_actor": [p.detach().numpy().copy() for p in nets["target_actor"].parameters()],
        "target_critic": [p.detach().numpy().copy() for p in nets["target_critic"].parameters()],
        "y": y.detach().numpy().astype(np.float32),
        "actor_value": value,
        "actor_grads": grads,
    }
