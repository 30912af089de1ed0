"""The shipped sample's stiffness file and the shipped seam's plan files are the bytes the code
wrote before the package was grouped into subpackages (``reference_outputs.py`` says how they are
made and what is replaced before the comparison)."""

from reference_outputs import REFERENCE, shipped_outputs


def test_fit_and_plan_write_the_reference_bytes(tmp_path):
    written = shipped_outputs(tmp_path)
    for name, data in written.items():
        assert data == (REFERENCE / name).read_bytes(), name
