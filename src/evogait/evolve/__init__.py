"""Evolution: the thesis' genetic algorithm (chapter 4) and its pure operators.

``evogait.evolve.operators`` holds selection, crossover, mutation and initialisation
(thesis sections 4.1 and 4.3-4.5) as pure numpy functions.
"""
