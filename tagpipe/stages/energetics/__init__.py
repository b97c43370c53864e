"""Per-stroke energetics of a deployment.

Modules
-------
core           the model's work, power and efficiency per fluke stroke
sensitivity    the model's power–speed exponent of the band (steady states or glide drag)
bands          ±1σ power and positive-work bands: amplitude, speed and parameter priors
inverse_response  how the tag-driven inverse's powers answer the priors and the fused speed
proxies        ODBA, VeDBA and MSA (tag tools definitions)
damage_window  which strokes a damaged stretch of the record reaches
plausibility   the run's figures against published and physical bounds
"""
