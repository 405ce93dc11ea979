# Table I, medium stiffness (the Ablation and FACTR conditions). K in N m/rad, D in N m s/rad.
name: medium
k: [200, 200, 370, 220, 100, 40, 30]
d: [20, 20, 30, 18, 8, 3, 3]
