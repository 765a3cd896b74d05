"""Batch work: jobs, where they run, and the plan that splits a render into them."""
