"""The LLM actor-critic: SmolLM2 backbone (frozen lower layers, trainable top) with MLP heads."""
