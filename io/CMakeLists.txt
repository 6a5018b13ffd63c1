# targets of io/ are added as the layer lands
