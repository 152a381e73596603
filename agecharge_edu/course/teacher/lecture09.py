"""The worked solutions and model answers of lecture 09's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "09.1": "ln|i_2| = ln i_02(T_ref) + E/(R T_ref) - E/(R T) - 2 alpha_c2 F eta_2 / (R T). "
    "At a fixed eta_2 the slope in 1/T is (-E - 2 alpha_c2 F eta_2) / R: the "
    "Arrhenius factor raises the rate with T, the Tafel factor exp(2 alpha_c2 F "
    "|eta_2| / RT) lowers it (the same overpotential is worth fewer thermal volts in "
    "a warmer cell). They balance at |eta_2| = E / (2 alpha_c2 F) = 38000 / 96485 V "
    "with alpha_c2 = 0.5. The charges of section 2 run eta_2 on both sides of it, so "
    "at a fixed eta_2 the temperature alone barely moves the rate: the warm cell "
    "loses less because its eta_2 is less negative (faster kinetics and transport "
    "lower the overpotentials in the negative electrode), not because the side "
    "reaction's Arrhenius factor is weak.",
    "09.2": "Section 2 found the warmer cell (poor cooling) losing less than the cooler "
    "one (good cooling), and both far less than the isothermal cell at 25 °C: predict "
    "a negative change. The pre-warmed cell starts 10 K higher, so its eta_2 is less "
    "negative from the first second, where the isothermal start spends its coldest "
    "minutes. Compute two runs of DFN(thermal=LumpedThermal(ambient_K=298.15, "
    "h_W_m2K=10.0, initial_K=T0)).simulate(np.full(1200, 7.5), soc0=0.2) with T0 "
    "None (25 °C) and 308.15, and 100 (Q_warm / Q_25 - 1) from each trajectory's last "
    "q_loss. The pre-warmed cell peaks higher (above 50 °C): on this model heat is "
    "cheap lithium, and the temperature bound is what keeps a planner from using it "
    "without limit.",
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "09.3": "The offline DFN optimum minimises the thermal plant's own loss with exact "
    "sensitivities that include the temperature state: it sees that a current spent "
    "early heats the cell, and that a warmer cell's eta_2 is less negative later, "
    "when the SOC is high and the side reaction costs most. So it front-loads the "
    "current, heats the cell towards the 45 °C bound (the study's offline peaks sit "
    "at or near the bound where the cooling is poor) and loses less. The loop "
    "re-plans every interval on the surrogate blended at the temperature it measures "
    "now and holds that blend for the whole horizon: its prediction of eta_2 (and "
    "so of the loss) does not improve with the heat the plan itself will make, so "
    "it sees no reason to warm the cell; it only follows the warming as it happens. "
    "Its heat model predicts the temperature, but only for the temperature bound, "
    "not for the surrogate's parameters. The gap to the optimum is largest where "
    "the heat matters most (poor cooling, a cold ambient) and small with good "
    "cooling, where the cell barely warms. To foresee the heat the planner would "
    "schedule the surrogate along its own predicted temperature: the interval "
    "model's matrices would be blended at T_j, the heat model's prediction at each "
    "sample, which makes the prediction depend on the currents through T as well "
    "as directly. The SCP would linearise that dependence too (a denser Jacobian, "
    "the blend's derivative in T), the identified temperature grid would need to "
    "cover the warm end, and the back-off would have to include the heat model's "
    "error propagated into eta_2. Each plan would cost more, and the plan would "
    "lean on a heat model identified at one cooling: a wrong conductance would then "
    "bias the loss it optimises, not only the bound.",
    "09.4": "The model ages the cell by one side reaction, the SEI's, driven by eta_2 "
    "during the charge, whose Arrhenius factor is the only way the temperature "
    "raises the loss, and it is outweighed by the lower overpotential. A real cell "
    "at 45 °C also ages at rest and in the rest of its cycle (calendar SEI growth, "
    "faster when warm, for the hours it stays warm after the charge), and by "
    "mechanisms the model has no term for: electrolyte oxidation and transition-"
    "metal dissolution at the positive electrode, binder and gas formation, "
    "particle cracking with its fresh SEI. Those grow with temperature without "
    "the compensation the lower overpotential gives the plating-side reaction. "
    "Plating itself, the reason to fear cold cells, is moved by the heat the other "
    "way. So a real optimum would trade the cold side's plating and SEI against "
    "the warm side's ageing and have an interior best temperature; strategies that "
    "heat the cell (the offline optimum, MSCC's high first step) would lose part of "
    "the lead this study gives them, and the ranking at poor cooling could move. "
    "The temperature bound is then not only a safety limit but a stand-in for the "
    "ageing the model leaves out; its cost in this study is an upper bound on what "
    "it costs a real cell, whose warm ageing would partly pay it back. Reading the "
    "study: it ranks strategies for the mechanism it models, with the heat that "
    "mechanism sees, and says nothing of the others.",
}
