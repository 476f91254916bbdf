"""Stage 5, running: the generated controllers as callables (symbolic, Python, C), the sensor
models and the closed-loop simulation.
"""
