"""acrl_node: a process of your own in an acrl run, on iceoryx2's Python binding.

    import acrl_node

    def reward(joint_state, presses):
        error = abs(joint_state.theta[0] - joint_state.target[0])
        return 1.0 if error <= 0.1 else -0.5

    acrl_node.reward.serve(reward)

``docs/nodes.md`` in the repository is the contract this package implements."""

from . import contract, feedback, messages, reward, tick
from .node import NodeError, Session

__all__ = ["contract", "feedback", "messages", "reward", "tick", "NodeError", "Session"]
