"""The kick task, written once over the engine read-outs: the actuator reference, the
episode (fall rule, fitness) and the evaluator the worker and the tools use."""
