"""Fixtures shared by the pytest files."""
import os

import numpy as np
import pytest

from models import features as F

POLICY_SAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "policy_samples.npz")


@pytest.fixture(scope="session")
def samples():
    """64 real samples of recorded expert episodes (models/dataset.py's arrays; 48 with >= 2
    people, 16 with nobody): float32, the episode ids kept as int32."""
    d = dict(np.load(POLICY_SAMPLES))
    assert str(d.pop("feature_fingerprint")) == F.FeatureSpec().fingerprint(), \
        f"{POLICY_SAMPLES}: made with other features than models/features.py"
    return {k: v.astype(np.float32) if v.dtype != np.int32 else v for k, v in d.items()}
