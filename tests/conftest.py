import mpmath
import pytest


@pytest.fixture(autouse=True)
def _restore_mp_dps():
    """Keep mpmath's global precision from leaking between tests."""
    dps = mpmath.mp.dps
    yield
    mpmath.mp.dps = dps
