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

# The ablation and analysis tables (vitar.tex, Tables tab:contact_magnitude, tab:egm_offline,
# tab:ram_offline, tab:sensitivity(a), tab:option_set), keyed by the port's variant names
# (harness ablations); "full" is Full ViTaR. Rates as fractions, avg as the paper's percent.
CONTACT_TABLE: dict[str, dict[str, float]] = {
    "wo_state": {"rec": 0.46, "unsafe": 0.16, "avg": 41.0},
    "wo_tac": {"rec": 0.61, "unsafe": 0.13, "avg": 46.0},
    "wo_both": {"rec": 0.40, "unsafe": 0.19, "avg": 36.0},
    "fixed_scale": {"rec": 0.57, "unsafe": 0.11, "avg": 45.0},
    "full": {"rec": 0.79, "unsafe": 0.04, "avg": 61.3},
}
EGM_TABLE: dict[str, dict[str, float]] = {  # cumulative: RawScore, PairRank, + Gap, + Restore
    "egm_raw_score": {"p_gt_b": 0.63, "b_gt_n": 0.60, "fpr_at_80_recall": 0.40, "avg": 38.0},
    "egm_pair_rank": {"p_gt_b": 0.73, "b_gt_n": 0.72, "fpr_at_80_recall": 0.25, "avg": 40.0},
    "egm_gap": {"p_gt_b": 0.71, "b_gt_n": 0.76, "fpr_at_80_recall": 0.29, "avg": 44.0},
    "full": {"p_gt_b": 0.83, "b_gt_n": 0.88, "fpr_at_80_recall": 0.12, "avg": 61.3},
}
RAM_TABLE: dict[str, dict[str, float]] = {
    "ram_egm_greedy": {"off_t1": 0.45, "rec": 0.41, "avg": 36.0},
    "ram_outcome_only": {"off_t1": 0.64, "rec": 0.56, "avg": 42.0},
    "ram_effect_only": {"off_t1": 0.51, "rec": 0.50, "avg": 42.0},
    "ram_unweighted": {"off_t1": 0.68, "rec": 0.61, "avg": 47.0},
    "ram_two_stage": {"off_t1": 0.62, "rec": 0.57, "avg": 44.0},
    "full": {"off_t1": 0.79, "rec": 0.79, "avg": 61.3},
}
RESTORATION_TABLE: dict[str, dict[str, float]] = {  # full = strict + down-weighted
    "restore_strict_pass": {"p_gt_b": 0.84, "b_gt_n": 0.89, "fpr_at_80_recall": 0.11,
                            "avg": 59.7},
    "full": {"p_gt_b": 0.83, "b_gt_n": 0.88, "fpr_at_80_recall": 0.12, "avg": 61.3},
    "restore_none": {"p_gt_b": 0.71, "b_gt_n": 0.76, "fpr_at_80_recall": 0.29, "avg": 44.0},
    "restore_relaxed": {"p_gt_b": 0.77, "b_gt_n": 0.82, "fpr_at_80_recall": 0.20, "avg": 54.8},
}
OPTION_TABLE: dict[str, dict[str, float]] = {
    "option_random": {"positive_coverage": 0.41, "best_gain": 0.13, "rec": 0.40, "pres": 0.65,
                      "unsafe": 0.31, "avg": 31.0},
    "full": {"positive_coverage": 0.72, "best_gain": 0.34, "rec": 0.79, "pres": 0.92,
             "unsafe": 0.04, "avg": 61.3},
}
# Table tab:sensitivity(b): repeated branch outcomes, K = 3 collections of the same groups;
# P>B / B>N agreement from tab:branch_stability_supp.
STABILITY_TABLE: dict[str, dict[str, float]] = {
    "UniVTAC": {"groups": 245, "k": 3, "sd_dq": 0.074, "spearman": 0.83, "kendall": 0.72,
                "labels": 0.89, "p_gt_b": 0.91, "b_gt_n": 0.93},
    "Physical": {"groups": 48, "k": 3, "sd_dq": 0.091, "spearman": 0.75, "kendall": 0.64,
                 "labels": 0.84, "p_gt_b": 0.87, "b_gt_n": 0.90},
}
# Table tab:multiscale_scaling: held-out decision states x scales {0.25, 0.5, 0.75, 1.0}.
MULTISCALE_TABLE: dict[str, dict[str, float]] = {
    "Fixed-1.0": {"states": 240, "exact": 0.34, "w1": 0.63, "error": 0.27, "regret": 0.15,
                  "success": 48.7, "unsafe": 0.12},
    "No fine tactile": {"states": 240, "exact": 0.46, "w1": 0.78, "error": 0.17,
                        "regret": 0.10, "success": 50.8, "unsafe": 0.10},
    "ViTaR scaling": {"states": 240, "exact": 0.68, "w1": 0.94, "error": 0.08, "regret": 0.04,
                      "success": 61.9, "unsafe": 0.04},
    "Discrete oracle": {"states": 240, "exact": 1.00, "w1": 1.00, "error": 0.00,
                        "regret": 0.00, "success": 68.4, "unsafe": 0.03},
}
# The families of the paper's ablations (analysis/ablation_orderings.py checks their orderings).
ABLATION_FAMILIES: dict[str, dict[str, dict[str, float]]] = {
    "contact / scale": CONTACT_TABLE, "EGM": EGM_TABLE, "RAM": RAM_TABLE,
    "restoration": RESTORATION_TABLE, "option set": OPTION_TABLE}
