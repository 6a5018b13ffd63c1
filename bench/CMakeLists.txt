# targets of bench/ are added as the layer lands
