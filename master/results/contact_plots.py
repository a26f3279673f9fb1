"""PNG of a wheel–rail profile pair's contact geometry (``ttbi contact-geometry``).

The data are computed by :func:`vehicle_fmu.wheelrail_geometry.contact_geometry_data` (pure, no
files); this module only draws them.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only: no screen on servers and CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vehicle_fmu.wheelrail_geometry import (FLANGEBACK, GAUGE, RAIL_INCLINATION, WHEEL_RADIUS,  # noqa: E402
                                            ContactGeometryData, contact_geometry_data)


def plot_contact_geometry(data: ContactGeometryData, out_png) -> str:
    """Draw ``data`` into ``out_png``: wheel and rail contact points (2 panels), Δr and the contact
    angles against the lateral displacement; the elastic contact dashed if ``data`` has it.
    Returns the path as a string."""
    d = data
    y_mm = d.y * 1e3
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    ax[0, 0].plot(d.wheel_y * 1e3, d.wheel_z * 1e3, "k-", lw=1, label=f"wheel {d.wheel_name}")
    ax[0, 0].plot(d.wheel_contact_y * 1e3, d.wheel_contact_z * 1e3, "r.", ms=3,
                  label="contact points (left wheel)")
    ax[0, 0].set(xlabel="wheel profile y (mm)", ylabel="radius increment (mm)", title="wheel contact points")
    ax[0, 0].invert_yaxis()
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].plot(d.rail_y * 1e3, d.rail_z * 1e3, "k-", lw=1, label=f"rail {d.rail_name} (upright)")
    ax[0, 1].plot(d.rail_contact_y * 1e3, d.rail_contact_z * 1e3, "b.", ms=3, label="contact points (left rail)")
    ax[0, 1].set(xlabel="rail profile y (mm)", ylabel="height (mm)", title="rail contact points")
    ax[0, 1].legend(fontsize=8)
    ax[1, 0].plot(y_mm, d.delta_r * 1e3, "k-", label="rigid contact")
    ax[1, 0].set(xlabel="wheelset lateral displacement (mm)", ylabel="r_left - r_right (mm)",
                 title=f"rolling-radius difference; tan γe({d.amplitude * 1e3:.0f} mm) = "
                       f"{d.equivalent_conicity:.3f}")
    ax[1, 1].plot(y_mm, np.degrees(d.delta_left), "r-", label="left")
    ax[1, 1].plot(y_mm, np.degrees(d.delta_right), "b--", label="right")
    ax[1, 1].set(xlabel="wheelset lateral displacement (mm)", ylabel="contact angle (deg)", title="contact angle")
    if d.elastic_delta_r is not None:
        lab = f"elastic, {d.wheel_load / 1e3:.1f} kN (penetration {d.penetration * 1e6:.1f} µm)"
        ax[1, 0].plot(y_mm, d.elastic_delta_r * 1e3, "m--", label=lab)
        ax[1, 1].plot(y_mm, np.degrees(d.elastic_delta_left), "m--", label="left, " + lab)
        ax[0, 0].plot(d.elastic_wheel_contact_y * 1e3, d.elastic_wheel_contact_z * 1e3, "c.", ms=1.5,
                      label="elastic contact points")
        ax[0, 0].legend(fontsize=8)
    ax[1, 0].legend(fontsize=8)
    ax[1, 1].legend(fontsize=8)
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.suptitle(f"{d.wheel_name} on {d.rail_name}, gauge {d.gauge * 1e3:.0f} mm, inclination "
                 f"1:{1 / d.rail_inclination:.0f}, flange-back {d.flangeback * 1e3:.0f} mm")
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
    return str(out_png)


def contact_geometry_main(profile_wheel: str = "S1002", profile_rail: str = "UIC60",
                          out_png: str = "contact_geometry.png", *, gauge: float = GAUGE,
                          rail_inclination: float = RAIL_INCLINATION, flangeback: float = FLANGEBACK,
                          wheel_radius: float = WHEEL_RADIUS, y_max: float = 10e-3,
                          amplitude: float = 3e-3, wheel_load: float | None = None) -> dict:
    """Plot the contact-point map, Δr and contact angles against lateral displacement (PNG), of the
    rigid contact and, with ``wheel_load`` (N), of the elastic equivalent contact at that load
    (dashed). Lengths in m, as :func:`~vehicle_fmu.wheelrail_geometry.contact_geometry_data`.

    Returns {"equivalent_conicity": tan γe at ``amplitude`` (EN 15302 ODE method, rigid), "png":
    path, "penetration": the elastic contact's virtual penetration (m) or None}.
    """
    data = contact_geometry_data(profile_wheel, profile_rail, gauge=gauge, rail_inclination=rail_inclination,
                                 flangeback=flangeback, wheel_radius=wheel_radius, y_max=y_max,
                                 amplitude=amplitude, wheel_load=wheel_load)
    png = plot_contact_geometry(data, out_png)
    return {"equivalent_conicity": data.equivalent_conicity, "png": png, "penetration": data.penetration}


__all__ = ["plot_contact_geometry", "contact_geometry_main"]
