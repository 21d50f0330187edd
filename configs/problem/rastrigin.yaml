kind: rastrigin
name: rastrigin
dim: 30
lower_bound: -5.12
upper_bound: 5.12
