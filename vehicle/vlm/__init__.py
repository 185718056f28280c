"""The VLM planner (``--planner vlm``): a SmolVLM-architecture model through transformers.

Pure modules (no torch / transformers): ``grammar`` (the answer grammar and its token masks),
``chat`` (chat template, image-token expansion, chain-of-thought and answer text). Heavy modules:
``model`` (presets, tokenizer, processor, loading, constrained greedy decoding), ``backend`` (the
planner), ``train`` and ``evaluate``; only these four load torch and transformers.
"""
