"""Simulated worlds of deep_local_nav: maps, suites (paper Table I) and the scenario generator.

    from worlds import generator
    scenario = generator.generate("E4", 17)
"""
