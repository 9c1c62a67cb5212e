"""mkdocs hooks.

- The figures under examples/figures are served as figures/ on the site, so the pages and the README
  show the same files without a copy of them in docs/.
- mkdocstrings reads the env docstrings from the source. The package's folders install under other
  names (``antmarch.envs`` is ``envs/``), which neither a static reading of the tree nor an
  editable install's import hook shows it, so the build lays out ``build/docs-src/antmarch/`` as
  links to the folders (mkdocs.yml points the handler there; build/ is not tracked).
"""

from __future__ import annotations

import shutil
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "build" / "docs-src"


def _lay_out_source() -> None:
    shutil.rmtree(SOURCE, ignore_errors=True)
    (SOURCE / "antmarch").mkdir(parents=True)
    for name in ("envs", "planners", "agents"):
        (SOURCE / "antmarch" / name).symlink_to(ROOT / name, target_is_directory=True)


# at import: mkdocs loads the hooks while it reads mkdocs.yml, before mkdocstrings resolves its paths
_lay_out_source()


def on_files(files, config):
    for png in sorted((ROOT / "examples" / "figures").glob("*.png")):
        files.append(
            File(
                f"figures/{png.name}",
                src_dir=str(ROOT / "examples"),
                dest_dir=config["site_dir"],
                use_directory_urls=config["use_directory_urls"],
            )
        )
    return files
