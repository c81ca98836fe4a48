"""Small custom plant files for the tests (each builds its design in seconds)."""

SCALAR = '''
name = "scalar"
description = "a scalar plant x' = 0.2 sin(x) + u (design ok in about a second)"
states = ["x"]
inputs = ["u"]

[dynamics]
f = ["0.2*sin(x)"]
G = [["1"]]
output = ["x"]

[sets]
X = { lower = [-1], upper = [1] }
U = { lower = [-2], upper = [2] }
E = { lower = [-0.01], upper = [0.01] }
W = "auto"

[controller]
tau = 0.1
N = 5
Q = "identity"
R = "identity"
'''

#: X ⊕ E reaches below -1.005, where the argument of the square root is negative.
SQRT = '''
name = "sqrt-plant"
description = "a scalar plant whose X + E leaves the domain of sqrt"
states = ["x"]
inputs = ["u"]

[dynamics]
f = ["-x + 0.1*sqrt(x + 1.005)"]
G = [["1"]]
output = ["x"]

[sets]
X = { lower = [-1], upper = [1] }
U = { lower = [-2], upper = [2] }
E = { lower = [-0.01], upper = [0.01] }
W = "auto"

[controller]
tau = 0.1
N = 5
Q = "identity"
R = "identity"
'''

#: X is the triangle x1 >= -1, x2 >= -1, x1 + x2 <= 1/3 (an H-polytope); E and U boxes.
TRIANGLE = '''
name = "triangle"
description = "a double integrator on a triangle"
states = ["x1", "x2"]
inputs = ["u"]

[dynamics]
f = ["x2", "0"]
G = [["0"], ["1"]]
output = ["x1"]

[sets]
X = { A = [[-1, 0], [0, -1], [1, 1]], b = [1, 1, "1/3"] }
U = { lower = [-1], upper = [1] }
E = { lower = [-0.1, -0.1], upper = [0.1, 0.1] }
W = "auto"
X0 = { lower = [-0.5, "-pi/10"], upper = [0.1, "pi/10"] }

[controller]
tau = 0.1
N = 5
Q = "identity"
R = "identity"
'''

#: T = (x1 + x1³/3, x2 (1 + x1²)) has no closed-form inverse (the Krawczyk preimages)
CUBIC = '''
name = "cubic-output"
description = "an oscillator with a cubic output map: its T has no closed-form inverse (tests)"
states = ["x1", "x2"]
inputs = ["u"]

[dynamics]
f = ["x2", "-x1"]
G = [["0"], ["1"]]
output = ["x1 + x1**3/3"]

[sets]
X = { lower = [-1, -1], upper = [1, 1] }
U = { lower = [-2], upper = [2] }
E = { lower = [-0.002, -0.002], upper = [0.002, 0.002] }
W = "auto"

[controller]
tau = 0.1
N = 8
Q = "identity"
R = "identity"
scheme = "tube"
'''
