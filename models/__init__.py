"""Robot descriptions of wbimp-drake, installed as package data (see models/package.xml)."""
