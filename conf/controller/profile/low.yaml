# Table I, low stiffness (compliant: yields to the partner). K in N m/rad, D in N m s/rad, joints 1..7.
# The same numbers live in pact/control/profiles.py (a test checks they agree).
name: low
k: [70, 70, 230, 90, 30, 20, 10]
d: [7, 7, 12, 6, 2, 1, 1]
