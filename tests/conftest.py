"""Shared pytest configuration. Slow tests carry ``@pytest.mark.slow``; CI runs them too."""
