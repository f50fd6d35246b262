# sample generator
