"""The worked solutions and model answers of lecture 01's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "01.1": "CCCV(10.0).run(plant) charges at 10 A until the terminal voltage meets "
    "4.2 V, then holds it. At 2C the overpotentials (ohmic, kinetic, concentration) "
    "are twice as large as at 1C, so 4.2 V is met at a much lower SOC, and the CV "
    "phase, where the current decays as the overpotentials relax, has to deliver "
    "most of the charge: far more than at 1C. The CV phase starts at the first "
    "sample at 4.2 V; its share is 1 - t_CV / t_charge.",
    "01.2": "Q_l is the time integral of the loss rate, eq. (7). At twice the current "
    "the charge takes half as long, so an unchanged rate would give a ratio of 0.5. "
    "The rate is exp(-2 alpha_c2 F eta2 / RT) times the side reaction's exchange "
    "current, and eta2 at the separator falls (more negative) with the current, "
    "so the rate grows faster than the time shrinks: the ratio is well above 1, "
    "which is the trade-off of section 6 (Discussion 01.3 gives the criterion).",
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "01.3": "Eq. (7) gives Q_l as the time integral of -a_s A_surf F int j2 dx, and eqs. (5)-(6) "
    "make j2 = -(i02 / F) exp(-2 alpha_c2 F eta2 / RT). The side reaction is fastest "
    "at the separator, so take eta2 there as representative (a constant factor for "
    "the spatial integral does not change the argument): Q_l ~ t_f * K * "
    "exp(-2 alpha_c2 F eta2 / RT), with K constant and eta2 a typical (e.g. "
    "time-averaged) value over the charge. A CC charge from s_0 to s_f takes "
    "t_f = C_b (s_f - s_0) / I, so t_f ~ 1/I. Take logarithms: ln Q_l = const - ln I "
    "- (2 alpha_c2 F / RT) eta2(I). Differentiate with respect to u = ln I (an "
    "e-fold of current is du = 1): d ln Q_l / du = -1 - (2 alpha_c2 F / RT) "
    "d eta2 / du. The loss grows with the current when this is positive, i.e. when "
    "-d eta2 / d ln I > RT / (2 alpha_c2 F): eta2 must fall by more than "
    "RT / (2 alpha_c2 F) (25.7 mV at 298.15 K, 24.4 mV at 283.15 K, with alpha_c2 = 0.5; "
    "a cold cell needs a slightly gentler fall, while its eta2 falls faster with "
    "the current, since its kinetics and transport are slower) per e-fold of the "
    "current. Then the faster charge loses more lithium even though it lasts "
    "shorter, and there is a trade-off to optimise; if eta2 moves less (e.g. a cell "
    "whose separator overpotential is dominated by the equilibrium potential, or a "
    "symmetric side reaction), the loss falls with the current and the fastest "
    "charge is also the gentlest. Exercise 01.2's ratio measures it: ln(ratio) / ln 2 "
    "= d ln Q_l / d ln I > 0.",
    "01.4": "The surface stoichiometry sn_surf (and sp_surf). Solid diffusion, eq. (1), is "
    "linear, and under a current the concentration in a particle bends sharply in a "
    "thin layer below its surface, the thinner the larger the current and the "
    "shorter the time since it changed (its depth scales as sqrt(D_s t)). Finite "
    "volumes with few shells smear that layer: the outermost shell's average lags "
    "the true surface value, so the surface excursion is under-estimated. The "
    "voltage follows through U_n(sn_surf) and U_p(sp_surf), and eta2 through the "
    "negative's surface potential, which the loss then amplifies exponentially "
    "(exp(-2 alpha_c2 F eta2 / RT): a millivolt is several per cent of Q_l). The "
    "electrolyte outputs ce0, ceL hardly change, since they are resolved by the "
    "through-thickness mesh, not the radial one.",
}
