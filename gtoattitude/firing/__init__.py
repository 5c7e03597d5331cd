"""The firing chain: from an attitude estimate to the manoeuvres, burns and firing decision."""
