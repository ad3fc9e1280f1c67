"""Mutation of genomes in the store: the NEAT operators (thesis fig. 20) and the EDA mutator."""
