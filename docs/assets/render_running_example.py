"""Makes docs/assets/running_example.png: the rgb_array frame of the running example.

Run from the repository root: ``.venv/bin/python docs/assets/render_running_example.py``.
The frame is taken after RO has played a few steps, so some actions run and some are done.
"""

from pathlib import Path

from PIL import Image

import baselines
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env

STEPS = 8
OUT = Path(__file__).parent / "running_example.png"

env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE),
                        stochastic="planexec_env/domains/delivery/stochastic.toml",
                        render_mode="rgb_array")
policy = baselines.make("ro", env)
obs, info = env.reset(seed=0)
for _ in range(STEPS):
    obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
    if terminated or truncated:
        break
Image.fromarray(env.render()).save(OUT)
print(OUT, info["clock"], info["actions_executed"])
