"""chop"""
