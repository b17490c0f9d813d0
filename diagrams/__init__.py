"""Scenario files of wbimp-drake, installed as package data: one per study of the paper."""
