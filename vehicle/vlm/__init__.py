"""The VLM runtime of the ego process (``--planner vlm``): a SmolVLM-architecture model through
transformers. May import the bottom layers of ``react_cosim`` and ``react_cosim.vehicle.react``; the learning
path (``react_cosim.learn``) imports it, never the other way round.

Pure modules (no torch / transformers): ``grammar`` (the answer grammar and its token masks),
``chat`` (chat template, image-token expansion, chain-of-thought and answer text), ``paths``.
Heavy modules: ``model`` (presets, tokenizer, processor, loading, constrained greedy decoding) and
``backend`` (the planner); only these load torch and transformers. Training and offline
evaluation live in ``react_cosim.learn``.
"""
