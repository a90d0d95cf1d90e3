"""The browser tests' Chromium helper says why a browser cannot start (the tests then
skip with that reason)."""

from __future__ import annotations

import pytest

from tests.viewer import chromium


def test_a_missing_chromium_is_named_with_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:
    """No Chromium at the path: BrowserUnavailable naming it and the install script."""
    missing = str(tmp_path / "chromium")
    monkeypatch.setattr(chromium, "CHROMIUM", missing)
    with pytest.raises(chromium.BrowserUnavailable, match=f"{missing} not found .*install"):
        chromium.start_browser()


def test_a_chromium_that_does_not_start_is_reported(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:
    """A 'Chromium' that exits at once: BrowserUnavailable saying it does not start."""
    pytest.importorskip("selenium")
    fake = tmp_path / "chromium"
    fake.write_text("#!/bin/sh\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(chromium, "CHROMIUM", str(fake))
    if not chromium.Path(chromium.CHROMEDRIVER).is_file():
        pytest.skip(f"no chromedriver at {chromium.CHROMEDRIVER}")
    with pytest.raises(chromium.BrowserUnavailable, match="Chromium does not start"):
        chromium.start_browser()
