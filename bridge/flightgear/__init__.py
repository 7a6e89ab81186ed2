"""``--flightgear [HOST:]PORT``: FlightGear's native FDM packets (FGNetFDM v24) over UDP."""
