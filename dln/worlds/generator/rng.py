"""The generator's random stream of a (suite, seed), shared with dln.worlds.crowds."""
import hashlib

import numpy as np


def stable_rng(suite, seed):
    """The random stream of (suite, seed): numpy's default_rng seeded from sha256("<suite>:<seed>")."""
    digest = hashlib.sha256(("%s:%d" % (suite, int(seed))).encode("utf-8")).digest()
    return np.random.default_rng(int.from_bytes(digest[:16], "little"))
