"""Studies of the generated C beyond compare: adversarial bounds, exact singularities and
parser fuzzing (robustness), and the float laws' accuracy near singularities."""
