"""Locates the MJCF files in the repository's top-level ``assets/`` folder."""

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parents[1] / "assets"


def asset_path(*parts: str) -> str:
    """Absolute path of ``assets/<parts>``; a clear error if the checkout lacks it."""
    path = ASSETS_DIR.joinpath(*parts)
    if not path.is_file():
        raise FileNotFoundError(
            f"asset {path} not found: phaforce-bench reads its MJCF from the repository's assets/ "
            "folder, so install it from a checkout with `pip install -e .`"
        )
    return str(path)
