"""The paper's relative reward (Section 4) as a process of your own: 1 within the threshold,
otherwise minus the distance to the target. Run it in place of the built-in source:

    acrl run --reward exec:'python3 examples/python/relative_reward.py'

In lockstep it gives the learner digest of `--reward relative`, to the bit."""

from acrl_node import reward


def relative(joint_state, presses):
    p = reward.config["reward"]
    error = abs(joint_state.theta - joint_state.target)
    return p["on_target"] if error <= p["threshold"] else -error


if __name__ == "__main__":
    reward.serve(relative)
