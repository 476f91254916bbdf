"""Stage 4, emission: the C and Python printers of CasADi instruction lists, the generated folder
(templates, golden vectors, manifest, firmware measurements) and its atomic writing.
"""
