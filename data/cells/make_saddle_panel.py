"""Write saddle_panel.obj: the doubly curved panel the shipped seam runs on (data/seams/README.md).

Top face ``z = 50 + 60 cos(pi x / 900) - y^2 / 1600`` (mm, table frame) over x -500 .. 500 mm and
y -200 .. 200 mm, 6 mm thick, closed at its edges; the OBJ is in metres. Run it from anywhere:
``python data/cells/make_saddle_panel.py``.
"""

from pathlib import Path

import numpy as np

THICKNESS_MM = 6.0


def top_surface_mm(x, y):
    return 50.0 + 60.0 * np.cos(np.pi * x / 900.0) - y ** 2 / 1600.0


def panel(nx: int = 21, ny: int = 9) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """Vertices (m) and triangles (0-based) of the closed panel."""
    x, y = np.meshgrid(np.linspace(-500, 500, nx), np.linspace(-200, 200, ny), indexing="ij")
    top = np.stack([x, y, top_surface_mm(x, y)], -1).reshape(-1, 3)
    bottom = top - [0.0, 0.0, THICKNESS_MM]
    vertices = np.concatenate([top, bottom]) / 1e3
    index = np.arange(nx * ny).reshape(nx, ny)
    offset = nx * ny
    faces = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            a, b, c, d = index[i, j], index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]
            faces += [(a, b, c), (a, c, d)]                                      # top, up
            faces += [(a + offset, c + offset, b + offset), (a + offset, d + offset, c + offset)]
    rim = ([index[i, 0] for i in range(nx)] + [index[-1, j] for j in range(1, ny)]
           + [index[i, -1] for i in range(nx - 2, -1, -1)]
           + [index[0, j] for j in range(ny - 2, 0, -1)])
    for a, b in zip(rim, rim[1:] + rim[:1]):
        faces += [(a, a + offset, b + offset), (a, b + offset, b)]
    return vertices, faces


def main() -> None:
    vertices, faces = panel()
    lines = ["# saddle_panel.obj: written by make_saddle_panel.py (metres, table frame)"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    Path(__file__).with_name("saddle_panel.obj").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
