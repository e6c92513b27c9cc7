"""Where the tests find the repository's own files."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCANS = ROOT / "examples" / "scans"  # the two real depth scans (examples/scans/README.md)
RESULTS = ROOT / "results"
