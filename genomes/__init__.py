"""The shipped genomes and worlds, installed as package data of ``morphogen.genomes``
(``morphogen.genome_path(name)``, ``morphogen genomes``)."""
