"""The paper's reported figures (vitar.tex), for tables that set the port's runs beside
them. These are numbers from the paper, never run here."""

from __future__ import annotations

TASK_ORDER = ("lift_bottle", "pull_out_key", "lift_can", "put_bottle", "insert_HDMI",
              "insert_tube", "grasp_classify")

# Table 1 (tab:main_results): success rate per UniVTAC task, 100 episodes each.
MAIN_TABLE: dict[str, tuple[float, ...]] = {
    "ACT": (0.42, 0.28, 0.20, 0.28, 0.15, 0.45, 0.50),
    "VITaL": (0.72, 0.47, 0.08, 0.32, 0.06, 0.34, 1.00),
    "ACT + UniVTAC": (0.71, 0.46, 0.29, 0.31, 0.28, 0.56, 0.99),
    "Tactile-VLA": (0.97, 0.32, 0.15, 0.10, 0.12, 0.56, 0.58),
    "pi0.5": (0.92, 0.38, 0.70, 0.14, 0.18, 0.38, 0.68),
    "OpenVLA-OFT (ref.)": (0.45, 0.33, 0.21, 0.08, 0.09, 0.55, 0.44),
    "ViTaR": (0.88, 0.55, 0.44, 0.35, 0.38, 0.69, 1.00),
}

# Table tab:rl_comparison: recovery, preservation, unsafe/early-termination rate, mean.
RL_TABLE: dict[str, dict[str, float]] = {
    "PPO-option": {"rec": 0.55, "pres": 0.66, "unsafe": 0.25, "mean": 0.360},
    "SAC-residual": {"rec": 0.45, "pres": 0.74, "unsafe": 0.31, "mean": 0.320},
    "ViTaR": {"rec": 0.79, "pres": 0.92, "unsafe": 0.04, "mean": 0.613},
}

PHYSICAL_ORDER = ("insert_hole", "lift_bottle_physical", "wipe_board")

# Physical-robot success (fig:physical_results, 20 trials per task). The text gives ViTaR's
# per task; for the others only their averages, from the gaps it states to ViTaR's 48.3%.
PHYSICAL_TABLE: dict[str, tuple[float, ...]] = {"ViTaR": (0.40, 0.65, 0.40)}
PHYSICAL_MEANS: dict[str, float] = {"ViTaR": 0.483, "Tactile-VLA": 0.333, "ACT": 0.267,
                                    "OpenVLA-OFT (ref.)": 0.183}

# Per suite: the paper's rows for it and their task order.
PAPER_ROWS: dict[str, tuple[dict[str, tuple[float, ...]], tuple[str, ...]]] = {
    "univtac": (MAIN_TABLE, TASK_ORDER), "physical": (PHYSICAL_TABLE, PHYSICAL_ORDER)}
