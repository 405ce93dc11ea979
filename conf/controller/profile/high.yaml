# Table I, high stiffness (stiff: tracks the selected motion firmly). K in N m/rad, D in N m s/rad.
name: high
k: [300, 300, 450, 310, 200, 110, 100]
d: [40, 40, 50, 30, 20, 10, 10]
