"""The paper's relative reward (Section 4) as a process of your own: 1 within the threshold,
otherwise minus the distance to the target. Run it in place of the built-in source:

    acrl run --reward exec:'python3 examples/python/relative_reward.py'

In lockstep it gives the learner digest of `--reward relative`, to the bit, for one joint or
several (one reward per joint)."""

from acrl_node import reward


def relative(joint_state, presses):
    p = reward.config["reward"]
    rewards = []
    for j in range(joint_state.joints):
        error = abs(joint_state.theta[j] - joint_state.target[j])
        rewards.append(p["on_target"] if error <= p["threshold"] else -error)
    return rewards


if __name__ == "__main__":
    reward.serve(relative)
