"""A teacher of your own: every half second (16 ticks at 33 Hz) it judges the arm, pressing the
positive key when the joint is within the task's threshold of the target and the negative one
when it is far off. Run it in place of the simulated teacher:

    acrl run --human exec:'python3 examples/python/teacher.py'
    acrl swap --run NAME feedback exec:'python3 examples/python/teacher.py'

Each press lands on the next tick; in lockstep the run is reproducible to the bit."""

from acrl_node import feedback

EVERY = 16


def judge(joint_state):
    if joint_state.header.seq % EVERY:
        return []
    keys, task = feedback.config["feedback"], feedback.config["reward"]
    # The worst joint decides: the arm is good when every joint is on target.
    error = max(abs(joint_state.theta[j] - joint_state.target[j]) for j in range(joint_state.joints))
    if error <= task["threshold"]:
        return [keys["positive"]]
    return [keys["negative"]] if error > 3 * task["threshold"] else []


if __name__ == "__main__":
    feedback.serve(judge)
