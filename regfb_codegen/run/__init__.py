"""Stage 5, running: the generated controllers as callables (symbolic, Python, C), the sensor
models, the joint encoders of the sampled loop and the closed-loop simulation.
"""
