iterations: 150
