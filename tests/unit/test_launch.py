"""What every `sqkf` process sets before it builds its first wire model: pydantic's search for
plugins among the installed distributions' entry points is off (some 20 ms of each start), unless
the user's environment says otherwise. A real pydantic, and a real plugin installed on the path
for the test, whose import leaves a mark."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

_BUILD_A_MODEL = ("import os; from sqkf.launch import without_pydantic_plugins; "
                  "{call}import protocol.models as m; m.Pose(x=0.0, y=0.0, theta=0.0)")


@pytest.fixture
def plugin_path(tmp_path: Path) -> Path:
    """A folder with a pydantic plugin distribution in it; importing the plugin writes ``loaded``."""
    dist = tmp_path / "markplugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: markplugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[pydantic]\nmark = markplugin_mod:plugin\n")
    (tmp_path / "markplugin_mod.py").write_text(
        f"from pathlib import Path\nPath({str(tmp_path / 'loaded')!r}).write_text('yes')\n"
        "class Plugin:\n"
        "    def new_schema_validator(self, *args, **kwargs):\n"
        "        return None, None, None  # observes nothing\n"
        "plugin = Plugin()\n")
    return tmp_path


def _build(plugin_path: Path, call: bool, **env: str) -> bool:
    """Build a wire model in a fresh process; True if pydantic loaded the plugin."""
    code = _BUILD_A_MODEL.format(call="without_pydantic_plugins(os.environ); " if call else "")
    environ = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    environ |= {"PYTHONPATH": os.pathsep.join([str(plugin_path), environ.get("PYTHONPATH", "")]), **env}
    subprocess.run([sys.executable, "-c", code], check=True, env=environ, timeout=60, capture_output=True)
    return (plugin_path / "loaded").exists()


def test_without_the_setting_pydantic_loads_an_installed_plugin(plugin_path: Path) -> None:
    """The baseline: the plugin is found and imported as the first model is built."""
    assert _build(plugin_path, call=False)


def test_a_sqkf_process_builds_its_models_with_no_plugin_search(plugin_path: Path) -> None:
    assert not _build(plugin_path, call=True)


def test_a_users_own_setting_is_kept(plugin_path: Path) -> None:
    """PYDANTIC_DISABLE_PLUGINS set to anything (here empty: every plugin on) is the user's to keep."""
    assert _build(plugin_path, call=True, PYDANTIC_DISABLE_PLUGINS="")
