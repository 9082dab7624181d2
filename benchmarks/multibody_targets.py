"""The multibody check of `multibody` plans at the target gaits, 10 steps each.

Run: ``.venv/bin/python benchmarks/multibody_targets.py``. Prints, per gait, the
multibody ZMP error against the reference in single support (MuJoCo inverse dynamics),
the smallest double-support margin inside both feet and the passes of the iteration.
"""

from ezr.consistency import plan_multibody
from ezr.params import Config
from ezr.pipeline import multibody_check
from ezr.provenance import print_provenance
from ezr.robots.model import load_model

GAITS = ((0.08, 0.4, 0.2), (0.16, 0.3, 0.1), (0.16, 0.5, 0.2), (0.16, 0.4, 0.2))


def main() -> None:
    print_provenance()
    model = load_model()
    print(f"{'gait':<22}{'RMS x/y [mm]':>16}{'max x/y [mm]':>16}{'DS margin':>11}{'passes':>8}")
    for stride, t_ss, t_ds in GAITS:
        config = Config().replace(
            gait={"steps": 10, "stride_m": stride, "single_support_s": t_ss,
                  "double_support_s": t_ds}
        )  # fmt: skip
        result = plan_multibody(config, model)
        _, m = multibody_check(result.pattern, model)
        print(
            f"{f'{stride} m, {t_ss}/{t_ds} s':<22}"
            f"{m['rms_x_m'] * 1e3:8.2f}/{m['rms_y_m'] * 1e3:.2f}"
            f"{m['max_x_m'] * 1e3:10.2f}/{m['max_y_m'] * 1e3:.2f}"
            f"{m['double_support_margin_min_m'] * 1e3:9.1f} mm{len(result.passes):>8}"
        )


if __name__ == "__main__":
    main()
