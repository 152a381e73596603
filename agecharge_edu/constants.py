"""Physical constants (CODATA 2018 exact values, as used by PyBaMM)."""

#: Faraday constant [C/mol].
F = 96485.33212
#: Universal gas constant [J/(mol K)].
R = 8.314462618
