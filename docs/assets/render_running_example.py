"""Makes docs/assets/running_example.png: the rgb_array frame of the running example.

``.venv/bin/python docs/assets/render_running_example.py`` (from any directory). The frame is
taken after RO has played a few steps, so some actions are done, some run (a robot on its
way is drawn between its two places) and some are pending.
"""

from pathlib import Path

from PIL import Image

import baselines
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE, STOCHASTIC_FILE
from planexec_env.envs import make_dispatch_env

STEPS = 10
OUT = Path(__file__).parent / "running_example.png"

env = make_dispatch_env(DOMAIN_FILE, RUNNING_EXAMPLE, stochastic=STOCHASTIC_FILE,
                        render_mode="rgb_array")
policy = baselines.make("ro", env)
obs, info = env.reset(seed=0)
for _ in range(STEPS):
    obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
    if terminated or truncated:
        break
Image.fromarray(env.render()).save(OUT)
print(OUT, info["clock"], info["actions_executed"])
