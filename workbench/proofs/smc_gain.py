"""Eq 35: eta > dbar for each scenario's disturbance bound."""

from __future__ import annotations

import math
from typing import Any

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim

ID = "smc-gain"
EQUATION = "12, 35"
STATEMENT = "The SMC gain exceeds the disturbance bound, eta > dbar, in every scenario."


def check(ctx: ProofContext) -> Claim:
    study = ctx.study
    rows: list[dict[str, Any]] = []
    margin = math.inf
    bounded_ok, any_noise = True, False
    for name, sc in study.scenarios.items():
        eta = study.eta_for(name)
        amp = abs(sc.excitation.amplitude) if sc.excitation.kind != "none" else 0.0
        row: dict[str, Any] = {"scenario": name, "eta": eta, "excitation_bound": amp}
        if sc.noise is None:
            row.update(dbar=amp, holds=eta > amp, margin=eta - amp)
            bounded_ok = bounded_ok and eta > amp
            margin = min(margin, eta - amp)
        else:
            any_noise = True
            sigma = math.sqrt(sc.noise.power / sc.noise.sample_time)
            # noise alone beyond eta (after the excitation stops): P(|N(0, sigma^2)| > eta)
            p_exceed = math.erfc(eta / (sigma * math.sqrt(2.0)))
            row.update(
                dbar=None,
                holds=False,
                noise_sigma=sigma,
                p_noise_sample_exceeds_eta=p_exceed,
                margin_3sigma=eta - amp - 3 * sigma,
                reason="Gaussian band-limited noise is unbounded: no dbar exists (eq 12 fails)",
            )
            margin = min(margin, eta - amp - 3 * sigma)
        rows.append(row)
    wc = study.worstcase
    rows.append(
        {
            "scenario": "worstcase (smc.eta)",
            "eta": study.smc.eta,
            "dbar": wc.dbar,
            "holds": study.smc.eta > wc.dbar,
            "margin": study.smc.eta - wc.dbar,
            "counted": False,  # a search setting, not one of the paper's scenarios
        }
    )
    verdict = "holds" if bounded_ok and not any_noise else "fails"
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=verdict,
        margin=margin,
        method=(
            "d = excitation (+ noise) entering with u (eq 11); noiseless: dbar = excitation "
            "amplitude; noisy: sigma = sqrt(power / sample_time) (Simulink band-limited white "
            "noise), unbounded, so eq 12 has no dbar; margin = min over scenarios of eta - dbar "
            "(noisy ones with the 3-sigma value). The paper gives no proof that eta > dbar "
            "suffices; only the stated inequality is checked"
        ),
        evidence={"scenarios": rows},
    )
