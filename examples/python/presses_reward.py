"""A reward source of your own, in twenty lines: the paper's fixed reward (Section 4) plus the
person's presses on the tick they land, without the decayed trace. Swap it into a run:

    acrl swap --run NAME reward exec:'python3 examples/python/presses_reward.py'

`presses` holds the values r_h of the presses due on this tick (+1 or -0.5, usually none); each
press says which joint it is about (`.joint`, None for every joint)."""

from acrl_node import reward


def fixed_plus_presses(joint_state, presses):
    p = reward.config["reward"]
    rewards = []
    for j in range(joint_state.joints):
        on_target = abs(joint_state.theta[j] - joint_state.target[j]) <= p["threshold"]
        fixed = p["on_target"] if on_target else p["fixed_off_target"]
        rewards.append(fixed + sum(r for r in presses if r.joint in (None, j)))
    return rewards


if __name__ == "__main__":
    reward.serve(fixed_plus_presses)
