"""planexec: robust execution of temporal plans as Gymnasium and PettingZoo environments.

``import planexec_env`` registers ``planexec/Delivery-v0`` and ``planexec/Dispatch-v0``.
"""

__version__ = "0.1.0"


def _register() -> None:
    try:
        from .envs import register_envs
    except ImportError:  # gymnasium missing: the planning layers still work
        return
    register_envs()


_register()
