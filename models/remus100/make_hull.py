"""Writes ``assets/hull.obj``: the REMUS 100 hull as a Myring profile of revolution.

Profile parameters from Prestero (2001), Table 2.1 (a, a_offset, b, c, c_offset, n, theta, d),
read from the plugin config of ``remus100.xml`` (keys ``hull_*``), where the engine plugin also
reads them to integrate the submerged volume. The body origin (centre of buoyancy) lies
``hull_x_nose`` = 0.611 m aft of the nose. Body axes are SNAME (x forward, y starboard, z down); the
hull is axisymmetric about x.

Run: python models/remus100/make_hull.py
"""

import math
import pathlib
import xml.etree.ElementTree as ET


def _hull_config() -> dict[str, float]:
    root = ET.parse(pathlib.Path(__file__).with_name("remus100.xml")).getroot()
    return {
        c.get("key"): float(c.get("value"))
        for c in root.iter("config")
        if c.get("key", "").startswith("hull_")
    }


_H = _hull_config()
A, A_OFF, B_MID, C, C_OFF = (_H[f"hull_{k}"] for k in ("a", "a_offset", "b", "c", "c_offset"))
N, THETA, D = _H["hull_n"], _H["hull_theta"], _H["hull_d"]
X_NOSE = _H["hull_x_nose"]  # nose tip, ahead of the centre of buoyancy [m]


def radius(xi: float) -> float:
    """Hull radius [m] at distance ``xi`` aft of the nose tip."""
    l_nose = A - A_OFF
    l_f = l_nose + B_MID
    if xi <= l_nose:
        return 0.5 * D * max(0.0, 1.0 - ((xi + A_OFF - A) / A) ** 2) ** (1.0 / N)
    if xi <= l_f:
        return 0.5 * D
    s = xi - l_f
    return (
        0.5 * D
        - (3 * D / (2 * C**2) - math.tan(THETA) / C) * s**2
        + (D / C**3 - math.tan(THETA) / C**2) * s**3
    )


def main(n_axial: int = 48, n_around: int = 32) -> None:
    """Writes ``assets/hull.obj``: ``n_axial`` cosine-spaced rings of ``n_around`` vertices, two tips."""
    length = A + B_MID + C - A_OFF - C_OFF
    xis = [length * (1 - math.cos(math.pi * i / (n_axial - 1))) / 2 for i in range(n_axial)]
    verts, faces = [], []
    verts.append((X_NOSE, 0.0, 0.0))
    for xi in xis:
        r = radius(xi)
        for k in range(n_around):
            a = 2 * math.pi * k / n_around
            verts.append((X_NOSE - xi, r * math.cos(a), r * math.sin(a)))
    verts.append((X_NOSE - length, 0.0, 0.0))
    ring = lambda i, k: 2 + i * n_around + (k % n_around)  # noqa: E731 (1-based OBJ index)
    # counter-clockwise seen from outside (outward normals)
    for k in range(n_around):
        faces.append((1, ring(0, k), ring(0, k + 1)))
    for i in range(n_axial - 1):
        for k in range(n_around):
            faces.append((ring(i, k), ring(i + 1, k + 1), ring(i, k + 1)))
            faces.append((ring(i, k), ring(i + 1, k), ring(i + 1, k + 1)))
    last = len(verts)
    for k in range(n_around):
        faces.append((last, ring(n_axial - 1, k + 1), ring(n_axial - 1, k)))
    out = pathlib.Path(__file__).with_name("assets") / "hull.obj"
    out.parent.mkdir(exist_ok=True)
    with out.open("w") as f:
        f.write("# REMUS 100 hull, Myring profile (Prestero 2001); written by make_hull.py\n")
        for v in verts:
            f.write("v %.6f %.6f %.6f\n" % v)
        for fc in faces:
            f.write("f %d %d %d\n" % fc)
    print(f"wrote {out}: {len(verts)} vertices, {len(faces)} faces, length {length:.4f} m")


if __name__ == "__main__":
    main()
